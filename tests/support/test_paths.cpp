// SPDX-License-Identifier: MIT
#include "test_paths.hpp"

namespace calib::test {

std::string source_dir() {
  return CALIB_SOURCE_DIR;
}
std::string binary_dir() {
  return CALIB_BINARY_DIR;
}

}  // namespace calib::test
