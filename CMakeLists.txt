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

# x86-64-v3 (AVX2, FMA) where the machine that builds Stride runs it: the identification's and the
# crowd's matrix products run about twice as fast (a viewer order change of the left leg at n = 10:
# 13.0 -> 6.2 ms; bench_ident). The same instruction set on every such machine, so that results agree
# between them; a machine without it builds for plain x86-64.
option(STRIDE_X86_64_V3 "Build for x86-64-v3 (AVX2, FMA) when the build machine runs it" ON)
if(STRIDE_X86_64_V3 AND CMAKE_SYSTEM_PROCESSOR MATCHES "x86_64|AMD64|amd64")
  include(CheckCXXSourceRuns)
  set(CMAKE_REQUIRED_FLAGS "-march=x86-64-v3")
  check_cxx_source_runs("int main() {
    __builtin_cpu_init();
    return __builtin_cpu_supports(\"avx2\") && __builtin_cpu_supports(\"fma\") ? 0 : 1;
  }" STRIDE_RUNS_X86_64_V3)
  unset(CMAKE_REQUIRED_FLAGS)
  if(STRIDE_RUNS_X86_64_V3)
    add_compile_options(-march=x86-64-v3)
  endif()
endif()

# Warnings are errors on our own targets only (not on third-party sources).
set(STRIDE_WARNINGS -Wall -Wextra -Wpedantic -Werror -Wno-unused-parameter)
if(STRIDE_RUNS_X86_64_V3 AND CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  # GCC 12's -Warray-bounds misreads Eigen's AVX packet loads of small fixed-size vectors (GCC bug
  # 106247, Eigen issue 2506): still shown, not an error.
  list(APPEND STRIDE_WARNINGS -Wno-error=array-bounds)
endif()

include(GNUInstallDirs)
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3 REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(Threads REQUIRED)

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
