# stride-viewer: GLFW + OpenGL 3.3 core + Dear ImGui 1.86 (Debian), GLM for view math.
enable_language(C)  # the generated GL loader
find_package(glfw3 3.3 REQUIRED)
find_package(OpenGL REQUIRED COMPONENTS OpenGL)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IMGUI REQUIRED IMPORTED_TARGET imgui)
find_package(glm REQUIRED)

# GL loader: glad2 from Debian's python3-glad, generated at configure time (offline: --reproducible).
find_program(GLAD_EXECUTABLE glad)
if(NOT GLAD_EXECUTABLE)
  message(FATAL_ERROR "glad not found: install python3-glad (scripts/setup.sh does), or configure with -DSTRIDE_BUILD_VIEWER=OFF")
endif()
set(GLAD_DIR ${CMAKE_CURRENT_BINARY_DIR}/glad)
if(NOT EXISTS ${GLAD_DIR}/src/gl.c)
  execute_process(
    COMMAND ${GLAD_EXECUTABLE} --api gl:core=3.3 --extensions= --out-path ${GLAD_DIR} --reproducible c
    RESULT_VARIABLE glad_result OUTPUT_QUIET)
  if(NOT glad_result EQUAL 0)
    message(FATAL_ERROR "glad failed (${glad_result})")
  endif()
endif()
add_library(stride_glad STATIC ${GLAD_DIR}/src/gl.c)
target_include_directories(stride_glad SYSTEM PUBLIC ${GLAD_DIR}/include)
set_target_properties(stride_glad PROPERTIES POSITION_INDEPENDENT_CODE ON)

# ImGui's GLFW and OpenGL3 backends, built with our loader (Debian's prebuilt ones use ImGui's own
# loader, which reads past its table in 1.86 and needs GLX).
set(IMGUI_BACKENDS /usr/share/doc/libimgui-dev/examples/backends)
add_library(stride_imgui_backends STATIC ${IMGUI_BACKENDS}/imgui_impl_glfw.cpp
                                         ${IMGUI_BACKENDS}/imgui_impl_opengl3.cpp)
target_compile_definitions(stride_imgui_backends PRIVATE IMGUI_IMPL_OPENGL_LOADER_CUSTOM)
target_compile_options(stride_imgui_backends PRIVATE -include glad/gl.h)
target_include_directories(stride_imgui_backends SYSTEM PUBLIC /usr/include/imgui/backends)
target_link_libraries(stride_imgui_backends PUBLIC PkgConfig::IMGUI stride_glad glfw)

# The viewer's state and logic without GL (also linked by tests/viewer/app_test).
add_library(stride_viewer_app STATIC src/app.cc src/controller.cc)
target_include_directories(stride_viewer_app PUBLIC src)
target_link_libraries(stride_viewer_app PUBLIC ident glm::glm PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(stride_viewer_app PRIVATE ${STRIDE_WARNINGS})
target_compile_definitions(stride_viewer_app PRIVATE STRIDE_VERSION="${PROJECT_VERSION}")

add_executable(stride-viewer src/main.cc src/ui.cc src/gl/renderer.cc)
target_link_libraries(stride-viewer PRIVATE stride_viewer_app stride_cli stride_imgui_backends stride_glad glfw
                                            OpenGL::OpenGL nlohmann_json::nlohmann_json stb)
target_compile_options(stride-viewer PRIVATE ${STRIDE_WARNINGS})
target_compile_definitions(stride-viewer PRIVATE STRIDE_VERSION="${PROJECT_VERSION}"
  STRIDE_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  STRIDE_INSTALL_DATA="${CMAKE_INSTALL_FULL_DATADIR}/stride")
install(TARGETS stride-viewer RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/shaders DESTINATION ${CMAKE_INSTALL_DATADIR}/stride)
