# SPDX-License-Identifier: MIT
# Unit tests of the wire codec (calib_proto) and the calibration record (calib_firmware).
add_library(calib_proto_golden_cases STATIC golden_cases.cpp)
target_link_libraries(calib_proto_golden_cases PUBLIC calib_proto)
calib_target_defaults(calib_proto_golden_cases)

# Writes the golden frames; run once, then freeze: proto_make_golden proto/wire/examples
add_executable(proto_make_golden make_golden.cpp)
target_link_libraries(proto_make_golden PRIVATE calib_proto_golden_cases calib_proto_golden)
calib_target_defaults(proto_make_golden)

calib_add_gtest(proto_unit_tests LABEL unit
  SOURCES golden_test.cpp crc32c_test.cpp cobs_test.cpp cal_record_test.cpp payload_test.cpp
          hid_report_test.cpp decoder_test.cpp frame_gen.cpp
  LIBS calib_proto_golden_cases calib_proto_golden calib_proto)

# The 10⁵-frame garbage splice and 10⁶-frame bit-flip properties (seconds in RelWithDebInfo).
calib_add_gtest(proto_stress_tests LABEL unit TIMEOUT 600
  SOURCES stress_test.cpp frame_gen.cpp
  LIBS calib_proto_golden_cases calib_proto)

# Independent cross-check: the Python reference decoder (written from the spec alone) decodes
# and parses every golden frame and a spliced garbage stream.
find_package(Python3 COMPONENTS Interpreter)
if(Python3_Interpreter_FOUND)
  get_filename_component(_calib_wire_dir ${CMAKE_CURRENT_SOURCE_DIR}/../../../proto/wire ABSOLUTE)
  add_test(NAME proto_golden_python_crosscheck
    COMMAND Python3::Interpreter ${_calib_wire_dir}/tools/wire_dump.py --selftest ${_calib_wire_dir}/examples)
  set_tests_properties(proto_golden_python_crosscheck PROPERTIES LABELS unit TIMEOUT 60)
endif()

# Acceptance of issue 3 from the outside: the spec-only Python client against the real mock
# device over a pty in a private temp dir (label sim: it runs a process for ~2 s).
if(Python3_Interpreter_FOUND AND TARGET mock_device)
  add_test(NAME proto_spec_client_vs_mock
    COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/probe_mock.py
            $<TARGET_FILE:mock_device> ${_calib_wire_dir}/tools/wire_probe.py)
  set_tests_properties(proto_spec_client_vs_mock PROPERTIES LABELS sim TIMEOUT 60)
endif()
