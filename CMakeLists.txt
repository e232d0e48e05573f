cmake_minimum_required(VERSION 3.20)
project(Stride VERSION 0.1.0 LANGUAGES CXX)

# One standard for every target of ours.
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(STRIDE_BUILD_VIEWER "Build the OpenGL viewer (needs GLFW, GL, ImGui)" ON)
option(STRIDE_BUILD_TESTS "Build the tests and benchmarks" ON)
option(STRIDE_BUILD_SLICOT_CHECK "Build the SLICOT cross-check test and benchmark" ON)
option(STRIDE_BUILD_FUZZERS "Build the libFuzzer targets (needs clang)" OFF)

# Warnings are errors on our own targets only (not on third-party sources).
set(STRIDE_WARNINGS -Wall -Wextra -Wpedantic -Werror -Wno-unused-parameter)

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)

add_subdirectory(engine)
add_subdirectory(ident)
if(STRIDE_BUILD_VIEWER)
  add_subdirectory(viewer)
endif()
if(STRIDE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

# Package config so another project can find_package(Stride).
include(CMakePackageConfigHelpers)
install(EXPORT StrideTargets NAMESPACE stride:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Stride)
configure_package_config_file(cmake/StrideConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/StrideConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Stride)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/StrideConfigVersion.cmake
  COMPATIBILITY SameMinorVersion)
install(FILES assets/default_model.json assets/default_model.pack DESTINATION ${CMAKE_INSTALL_DATADIR}/stride)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/StrideConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/StrideConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/Stride)
