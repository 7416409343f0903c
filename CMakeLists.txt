cmake_minimum_required(VERSION 3.16)
project(regrasp VERSION 0.1.0 LANGUAGES CXX)

set(REGRASP_TOP_LEVEL OFF)
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(REGRASP_TOP_LEVEL ON)
endif()
option(REGRASP_BUILD_TESTS "Build the tests" ${REGRASP_TOP_LEVEL})
option(REGRASP_BUILD_BENCH "Build the benchmarks" ${REGRASP_TOP_LEVEL})
option(REGRASP_BUILD_TOOLS "Build the regrasp command line" ON)
option(REGRASP_BUILD_PYTHON "Build the Python module (tools/python, pybind11)" ON)
option(REGRASP_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
# The allocation check (tests/CMakeLists.txt) builds a second copy of the core; the sanitized
# pass of tools/test leaves it out (allocations do not change under the sanitizers, and the same
# core sources run sanitized in test_core).
option(REGRASP_NO_MALLOC_TEST "Build the allocation check (the core with EIGEN_RUNTIME_NO_MALLOC)" ON)
option(REGRASP_FUZZ "Build the libFuzzer targets (needs clang)" OFF)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

if(REGRASP_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(IPOPT REQUIRED IMPORTED_TARGET ipopt)
find_package(ompl REQUIRED)
find_package(Boost REQUIRED COMPONENTS serialization filesystem system)
find_package(Qhull REQUIRED)
find_package(fcl REQUIRED)
find_package(CLI11 QUIET)
find_package(Threads REQUIRED)

# libFuzzer build (tests/fuzz, tools/fuzz): everything, the core and planner included, carries the
# coverage instrumentation and ASan + UBSan; only the fuzz targets link libFuzzer's main. Asserts
# stay on (Eigen's size checks catch writes past a bounded matrix that ASan cannot see).
if(REGRASP_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "REGRASP_FUZZ needs clang: configure with CC=clang CXX=clang++")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined
    -fno-omit-frame-pointer -UNDEBUG)
  add_link_options(-fsanitize=address,undefined)
endif()

add_subdirectory(core)
add_subdirectory(planner)
if(REGRASP_BUILD_TOOLS OR REGRASP_BUILD_BENCH OR REGRASP_BUILD_PYTHON)
  add_subdirectory(tools)
endif()

if(REGRASP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(REGRASP_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# The package: `find_package(regrasp)` gives regrasp::core and regrasp::planner, and
# regrasp::physics where MuJoCo is found (tools/cmake/regraspConfig.cmake.in). The libraries are
# static, so the config finds their private dependencies too. tests/cmake_export is a consumer.
include(CMakePackageConfigHelpers)
install(EXPORT regraspTargets NAMESPACE regrasp:: DESTINATION lib/cmake/regrasp)
install(EXPORT regraspPhysicsTargets NAMESPACE regrasp:: DESTINATION lib/cmake/regrasp)
write_basic_package_version_file(${CMAKE_CURRENT_BINARY_DIR}/regraspConfigVersion.cmake
  COMPATIBILITY SameMajorVersion)
configure_file(${CMAKE_CURRENT_SOURCE_DIR}/tools/cmake/regraspConfig.cmake.in
  ${CMAKE_CURRENT_BINARY_DIR}/regraspConfig.cmake @ONLY)
install(FILES ${CMAKE_CURRENT_BINARY_DIR}/regraspConfig.cmake
  ${CMAKE_CURRENT_BINARY_DIR}/regraspConfigVersion.cmake DESTINATION lib/cmake/regrasp)
