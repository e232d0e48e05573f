find_package(GTest REQUIRED)

# One CTest entry per test file, mirroring the source tree.
function(stride_test name source)
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ident GTest::gtest_main ${ARGN})
  target_compile_options(${name} PRIVATE ${STRIDE_WARNINGS})
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(${name} PRIVATE
    STRIDE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STRIDE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
  add_test(NAME ${name} COMMAND ${name})
endfunction()

stride_test(po_moesp_test ident/po_moesp_test.cc)
stride_test(bd_moments_test ident/bd_moments_test.cc)
stride_test(exp_map_test engine/exp_map_test.cc)
stride_test(model_file_test engine/model_file_test.cc)
stride_test(skeleton_test engine/skeleton_test.cc)
stride_test(bvh_import_test ident/bvh_import_test.cc)
stride_test(walk_fit_test ident/walk_fit_test.cc)
stride_test(bezier_path_test engine/bezier_path_test.cc)
stride_test(synthesizer_test engine/synthesizer_test.cc)
stride_test(mannequin_test engine/mannequin_test.cc)
stride_test(batch_synthesizer_test engine/batch_synthesizer_test.cc)
stride_test(locomotion_test engine/locomotion_test.cc)
stride_test(wander_test engine/wander_test.cc)
stride_test(walk_export_test engine/walk_export_test.cc TinyGLTF::TinyGLTF)
stride_test(character_test engine/character_test.cc TinyGLTF::TinyGLTF)
stride_test(gait_report_test ident/gait_report_test.cc)
stride_test(training_pack_test ident/training_pack_test.cc)
stride_test(fuzz_regression_test fuzz/fuzz_regression_test.cc)
if(STRIDE_BUILD_SLICOT_CHECK)
  enable_language(Fortran)
  find_library(SLICOT_LIB slicot REQUIRED)
  find_package(LAPACK REQUIRED)
  stride_test(slicot_test ident/slicot_test.cc ${SLICOT_LIB} ${LAPACK_LIBRARIES} gfortran)
endif()

# The README's bad-input table, row by row (the viewer's rows when the viewer is built).
if(STRIDE_BUILD_VIEWER)
  set(STRIDE_VIEWER_FOR_TESTS $<TARGET_FILE:stride-viewer>)
else()
  set(STRIDE_VIEWER_FOR_TESTS -)
endif()
add_test(NAME bad_inputs_test COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/bad_inputs_test.py
         $<TARGET_FILE:stride> ${STRIDE_VIEWER_FOR_TESTS} ${PROJECT_SOURCE_DIR})

add_test(NAME cli_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli_test.sh $<TARGET_FILE:stride> ${PROJECT_SOURCE_DIR})

# Benchmarks (figures, not tests): build/tests/bench_ident
find_package(benchmark QUIET)
if(benchmark_FOUND AND STRIDE_BUILD_SLICOT_CHECK)
  add_executable(bench_ident bench/bench_ident.cc)
  target_link_libraries(bench_ident PRIVATE ident benchmark::benchmark ${SLICOT_LIB} ${LAPACK_LIBRARIES} gfortran)
  target_include_directories(bench_ident PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_compile_definitions(bench_ident PRIVATE
    STRIDE_SOURCE_DIR="${PROJECT_SOURCE_DIR}" STRIDE_SHARED_DIR="${PROJECT_SOURCE_DIR}/../shared")
endif()

# libFuzzer targets (clang only): cmake -DCMAKE_CXX_COMPILER=clang++ -DSTRIDE_BUILD_FUZZERS=ON
if(STRIDE_BUILD_FUZZERS)
  foreach(f bvh_fuzzer model_fuzzer path_fuzzer pack_fuzzer csv_fuzzer jointmap_fuzzer character_fuzzer)
    add_executable(${f} fuzz/${f}.cc)
    target_link_libraries(${f} PRIVATE ident)
    target_include_directories(${f} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_compile_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined)
    target_link_options(${f} PRIVATE -fsanitize=fuzzer,address,undefined)
  endforeach()
endif()

# Exports re-imported by the Khronos validator, three.js and Blender (tools from scripts/setup.sh).
add_test(NAME export_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/export/export_test.sh $<TARGET_FILE:stride> ${PROJECT_SOURCE_DIR})

# The walk retargeted onto rigs Blender makes headless (tests/retarget/retarget_test.sh).
add_test(NAME retarget_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/retarget/retarget_test.sh $<TARGET_FILE:stride> ${PROJECT_SOURCE_DIR})
set_tests_properties(retarget_test PROPERTIES TIMEOUT 600)

# Synthesis and export benchmarks: build/tests/bench_synth
if(benchmark_FOUND)
  add_executable(bench_synth bench/bench_synth.cc)
  target_link_libraries(bench_synth PRIVATE engine benchmark::benchmark TinyGLTF::TinyGLTF)
  target_compile_definitions(bench_synth PRIVATE STRIDE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
endif()

# The viewer under Xvfb, driven with xdotool (tests/viewer/viewer_test.sh).
if(STRIDE_BUILD_VIEWER)
  find_package(X11 REQUIRED)
  find_package(PkgConfig REQUIRED)
  pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
  add_executable(viewer_check viewer/viewer_check.cc)
  target_link_libraries(viewer_check PRIVATE engine nlohmann_json::nlohmann_json PkgConfig::STB)
  target_compile_options(viewer_check PRIVATE ${STRIDE_WARNINGS})
  add_executable(wm_close viewer/wm_close.cc)
  target_link_libraries(wm_close PRIVATE X11::X11)
  add_test(NAME viewer_test COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/viewer/viewer_test.sh
           $<TARGET_FILE:stride-viewer> $<TARGET_FILE:viewer_check> $<TARGET_FILE:wm_close> ${PROJECT_SOURCE_DIR})
  set_tests_properties(viewer_test PROPERTIES TIMEOUT 300)
  stride_test(viewer_app_test viewer/app_test.cc stride_viewer_app nlohmann_json::nlohmann_json)
  stride_test(viewer_controller_test viewer/controller_test.cc stride_viewer_app)
endif()
