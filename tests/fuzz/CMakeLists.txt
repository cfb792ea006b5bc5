# SPDX-License-Identifier: MIT
# Fuzzing of the wire codec.
#  * wire_fuzz_smoke (label fuzz): the fuzz entry over 200 000 deterministic random and
#    mutated inputs under the normal compiler — always built with the tests.
#  * libFuzzer targets, only with -DCALIB_BUILD_FUZZ=ON and clang:
#      fuzz_cal_record  (C: record parser + CRC)   needs CMAKE_C_COMPILER=clang
#      fuzz_wire        (C++: decoder, HID, parsers) needs a clang++ whose C++ library has
#                        a usable std::expected (clang >= 16 with libstdc++ 12, or libc++)
#    e.g. cmake -S . -B build/fuzz -G Ninja -DCALIB_BUILD_FUZZ=ON -DCMAKE_C_COMPILER=clang
#         cmake --build build/fuzz --target fuzz_cal_record && build/fuzz/tests/fuzz/fuzz_cal_record -max_total_time=60
add_library(calib_wire_fuzz_entry STATIC wire_fuzz_entry.cpp)
target_link_libraries(calib_wire_fuzz_entry PUBLIC calib_proto)
calib_target_defaults(calib_wire_fuzz_entry)

calib_add_gtest(wire_fuzz_smoke LABEL fuzz
  SOURCES fuzz_smoke_test.cpp
  LIBS calib_wire_fuzz_entry calib_proto_golden)

if(CALIB_BUILD_FUZZ)
  get_filename_component(_calib_proto_dir ${CMAKE_CURRENT_SOURCE_DIR}/../../proto ABSOLUTE)
  set(_calib_fuzz_flags -fsanitize=fuzzer,address,undefined -fno-omit-frame-pointer)
  set(_calib_fw ${_calib_proto_dir}/firmware)
  if(CMAKE_C_COMPILER_ID STREQUAL "Clang")
    # The firmware sources are compiled into the target so they carry coverage instrumentation.
    add_executable(fuzz_cal_record fuzz_cal_record.c ${_calib_fw}/cal_record.c ${_calib_fw}/cal_crc32c.c)
    target_include_directories(fuzz_cal_record PRIVATE ${_calib_proto_dir}/include ${_calib_fw})
    target_compile_options(fuzz_cal_record PRIVATE ${_calib_fuzz_flags} -Wall -Wextra -Wpedantic)
    target_link_options(fuzz_cal_record PRIVATE ${_calib_fuzz_flags})
  else()
    message(STATUS "fuzz_cal_record skipped: CMAKE_C_COMPILER is not clang")
  endif()

  include(CheckCXXSourceCompiles)
  check_cxx_source_compiles([=[
    #include <expected>
    #include <string>
    std::expected<int, std::string> f() { return std::unexpected(std::string("e")); }
    int main() { auto r = f(); return r ? 1 : 0; }]=] CALIB_CXX_HAS_EXPECTED)
  if(CMAKE_CXX_COMPILER_ID STREQUAL "Clang" AND CALIB_CXX_HAS_EXPECTED)
    add_executable(fuzz_wire fuzz_wire.cpp wire_fuzz_entry.cpp
      ${_calib_proto_dir}/src/cobs.cpp ${_calib_proto_dir}/src/frame.cpp
      ${_calib_proto_dir}/src/msg_info.cpp ${_calib_proto_dir}/src/msg_samples.cpp
      ${_calib_proto_dir}/src/msg_cal.cpp ${_calib_proto_dir}/src/msg_control.cpp
      ${_calib_proto_dir}/src/names.cpp ${_calib_proto_dir}/src/hid_report.cpp
      ${_calib_proto_dir}/../common/src/result.cpp)
    target_include_directories(fuzz_wire PRIVATE ${_calib_proto_dir}/include ${_calib_proto_dir}/../common/include
      ${_calib_proto_dir}/src)
    target_link_libraries(fuzz_wire PRIVATE calib_firmware)
    target_compile_options(fuzz_wire PRIVATE ${_calib_fuzz_flags})
    target_link_options(fuzz_wire PRIVATE ${_calib_fuzz_flags})
  else()
    message(STATUS "fuzz_wire skipped: needs clang++ with a usable std::expected (clang >= 16 or libc++)")
  endif()
endif()
