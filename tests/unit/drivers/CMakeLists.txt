# SPDX-License-Identifier: MIT
# Unit tests of calib_drivers: transports, ring, families, discovery (label unit).
# test_family/ is a test-only device family (see drivers/_template/README.md).
calib_add_gtest(drivers_unit_tests LABEL unit
  SOURCES transport_test.cpp ring_test.cpp wire_device_test.cpp text_stream_test.cpp packet_transport_test.cpp discovery_test.cpp
          probe_chain_test.cpp exclusive_port_test.cpp device_limits_test.cpp paced_reader_test.cpp stream_health_test.cpp test_family/line_family.cpp test_family/line_family_test.cpp
  LIBS calib_drivers)
target_include_directories(drivers_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../../drivers ${CMAKE_CURRENT_SOURCE_DIR})
add_subdirectory(families)
