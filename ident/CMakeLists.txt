# ident: offline identification. Depends on engine; no GL.
add_library(ident STATIC
  src/bvh_import.cc
  src/clip.cc
  src/signals.cc
  src/po_moesp.cc
  src/signal_scaling.cc
  src/walk_fit.cc
  src/model_selection.cc
  src/bd_moments.cc
  src/evaluate.cc
  src/sysid_csv.cc
  src/gait_report.cc
  src/training_pack.cc
)
add_library(stride::ident ALIAS ident)
set_target_properties(ident PROPERTIES OUTPUT_NAME stride_ident POSITION_INDEPENDENT_CODE ON)
target_include_directories(ident PUBLIC
  $<BUILD_INTERFACE:${CMAKE_CURRENT_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_libraries(ident PUBLIC engine Eigen3::Eigen PRIVATE Threads::Threads)
target_compile_definitions(ident PRIVATE STRIDE_VERSION="${PROJECT_VERSION}")
target_compile_options(ident PRIVATE ${STRIDE_WARNINGS})

# Option helpers shared by the command-line programs (header only, on CLI11).
find_package(CLI11 2 REQUIRED)
add_library(stride_cli INTERFACE)
target_include_directories(stride_cli INTERFACE ${CMAKE_CURRENT_SOURCE_DIR}/tools)
target_link_libraries(stride_cli INTERFACE CLI11::CLI11)

# The command-line tool.
add_executable(stride tools/stride_main.cc tools/synth_command.cc)
target_link_libraries(stride PRIVATE ident nlohmann_json::nlohmann_json stride_cli)
target_compile_options(stride PRIVATE ${STRIDE_WARNINGS})
target_compile_definitions(stride PRIVATE STRIDE_VERSION="${PROJECT_VERSION}"
  STRIDE_SOURCE_ASSETS="${PROJECT_SOURCE_DIR}/assets"
  STRIDE_INSTALL_ASSETS="${CMAKE_INSTALL_FULL_DATADIR}/stride")

install(TARGETS ident EXPORT StrideTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS stride RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY include/stride DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
