# SPDX-License-Identifier: MIT
# Fuzzing (docs/testing.md §fuzzing).
#  * wire_fuzz_smoke (label fuzz): the wire fuzz entry over 200 000 deterministic random and
#    mutated inputs under the normal compiler — always built with the tests.
#  * libFuzzer targets, only with -DCALIB_BUILD_FUZZ=ON and clang (tools/fuzz.sh uses clang-16):
#      fuzz_cal_record  (C: record parser + CRC)   needs CMAKE_C_COMPILER=clang
#      fuzz_wire, fuzz_mavlink, fuzz_ximu3, fuzz_witmotion, fuzz_text_stream, fuzz_varlink,
#      fuzz_csv, fuzz_options (C++, harness/) need a clang++ whose C++ library has a usable
#                        std::expected (clang >= 16 with libstdc++ 12, or libc++)
#    calib_fuzzers builds them all and nothing else; seeds are in corpus/<harness>/.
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
    # Each harness compiles the parser sources it tests into itself, so they carry coverage
    # instrumentation and the fuzz build compiles nothing else.
    set(_calib_root ${_calib_proto_dir}/..)
    set(_calib_fuzz_targets)
    function(calib_add_fuzzer name)
      cmake_parse_arguments(ARG "" "" "SOURCES;INCLUDES;LIBS" ${ARGN})
      add_executable(${name} ${ARG_SOURCES} ${_calib_root}/common/src/result.cpp)
      target_include_directories(${name} PRIVATE ${_calib_root}/common/include ${ARG_INCLUDES})
      target_link_libraries(${name} PRIVATE ${ARG_LIBS})
      target_compile_options(${name} PRIVATE ${_calib_fuzz_flags} -fno-sanitize-recover=undefined
        -Wall -Wextra -Wpedantic)
      target_link_options(${name} PRIVATE ${_calib_fuzz_flags})
      set(_calib_fuzz_targets ${_calib_fuzz_targets} ${name} PARENT_SCOPE)
    endfunction()

    calib_add_fuzzer(fuzz_wire SOURCES fuzz_wire.cpp wire_fuzz_entry.cpp
      ${_calib_proto_dir}/src/cobs.cpp ${_calib_proto_dir}/src/frame.cpp
      ${_calib_proto_dir}/src/msg_info.cpp ${_calib_proto_dir}/src/msg_samples.cpp
      ${_calib_proto_dir}/src/msg_cal.cpp ${_calib_proto_dir}/src/msg_control.cpp
      ${_calib_proto_dir}/src/names.cpp ${_calib_proto_dir}/src/hid_report.cpp
      INCLUDES ${_calib_proto_dir}/include ${_calib_proto_dir}/src
      LIBS calib_firmware)
    set(_drv ${_calib_root}/drivers)
    calib_add_fuzzer(fuzz_mavlink SOURCES harness/fuzz_mavlink.cpp ${_drv}/mavlink/frame.cpp ${_drv}/mavlink/messages.cpp
      INCLUDES ${_drv})
    calib_add_fuzzer(fuzz_ximu3 SOURCES harness/fuzz_ximu3.cpp ${_drv}/x_imu3/framing.cpp
      ${_drv}/x_imu3/data_messages.cpp ${_drv}/x_imu3/commands.cpp
      INCLUDES ${_drv} LIBS nlohmann_json::nlohmann_json)
    calib_add_fuzzer(fuzz_witmotion SOURCES harness/fuzz_witmotion.cpp ${_drv}/witmotion/packets.cpp
      INCLUDES ${_drv})
    calib_add_fuzzer(fuzz_text_stream SOURCES harness/fuzz_text_stream.cpp ${_drv}/text_stream/text_parser.cpp
      INCLUDES ${_drv}/include ${_calib_proto_dir}/include)
    calib_add_fuzzer(fuzz_varlink SOURCES harness/fuzz_varlink.cpp ${_calib_root}/daemon/control/varlink_message.cpp
      INCLUDES ${_calib_root}/daemon/control LIBS nlohmann_json::nlohmann_json)
    set(_sio ${_calib_root}/daemon/solver/io)
    calib_add_fuzzer(fuzz_csv SOURCES harness/fuzz_csv.cpp ${_sio}/src/csv_recording.cpp ${_sio}/src/csv_header.cpp
      ${_calib_root}/daemon/solver/src/sample_array.cpp
      INCLUDES ${_sio}/include ${_calib_root}/daemon/solver/include LIBS Eigen3::Eigen fmt::fmt)
    set(_ses ${_calib_root}/daemon/session)
    calib_add_fuzzer(fuzz_options SOURCES harness/fuzz_options.cpp ${_ses}/src/options_codec.cpp
      ${_ses}/src/pose_plan.cpp ${_ses}/src/session_types.cpp ${_calib_root}/daemon/solver/src/names.cpp
      ${_calib_root}/daemon/solver/src/gravity.cpp
      INCLUDES ${_ses}/include ${_calib_root}/daemon/solver/include ${_calib_root}/daemon/flash/include
      ${_calib_root}/drivers/include LIBS nlohmann_json::nlohmann_json Eigen3::Eigen)
    # The harnesses only, without the rest of the project: tools/fuzz.sh builds this target.
    add_custom_target(calib_fuzzers)
    add_dependencies(calib_fuzzers ${_calib_fuzz_targets})
    if(TARGET fuzz_cal_record)
      add_dependencies(calib_fuzzers fuzz_cal_record)
    endif()
  else()
    message(STATUS "C++ fuzzers skipped: need clang++ with a usable std::expected (clang >= 16 or libc++)")
  endif()
endif()
