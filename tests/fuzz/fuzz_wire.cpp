// SPDX-License-Identifier: MIT
// libFuzzer target: the wire frame decoder, HID reassembly and every payload parser.
// Build: see tests/fuzz/CMakeLists.txt (CALIB_BUILD_FUZZ=ON with a suitable clang).
#include <cstdlib>

#include "wire_fuzz_entry.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (calib::proto::fuzz::run_one(data, size).violations != 0) {
    std::abort();
  }
  return 0;
}
