# SPDX-License-Identifier: MIT
# calibd — calibration station for MEMS accelerometers and IMUs.
cmake_minimum_required(VERSION 3.25)
project(calibd VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 23)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_C_STANDARD 11)
set(CMAKE_C_STANDARD_REQUIRED ON)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE RelWithDebInfo CACHE STRING "Build type" FORCE)
endif()

option(CALIB_BUILD_TESTS "Build the test suite" ON)
option(CALIB_BUILD_BENCH "Build the benchmarks" ON)
option(CALIB_BUILD_FUZZ "Build libFuzzer targets (needs clang)" OFF)
set(CALIB_SANITIZE "" CACHE STRING "Sanitizers: empty, 'address;undefined' or 'thread'")

include(cmake/CalibCommon.cmake)
include(cmake/CalibDependencies.cmake)

add_subdirectory(common)
add_subdirectory(proto)
add_subdirectory(drivers)
add_subdirectory(daemon)
add_subdirectory(mock_device)
add_subdirectory(tools)
add_subdirectory(dist)

if(CALIB_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
  calib_write_test_target_lists()
endif()
if(CALIB_BUILD_BENCH)
  add_subdirectory(bench)
endif()
