# SPDX-License-Identifier: MIT
# Shared test support: the source and build tree paths (test_paths.hpp).
add_library(calib_test_paths STATIC test_paths.cpp)
calib_target_defaults(calib_test_paths)
target_include_directories(calib_test_paths PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
target_compile_definitions(calib_test_paths PRIVATE
  CALIB_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
  CALIB_BINARY_DIR="${PROJECT_BINARY_DIR}")
