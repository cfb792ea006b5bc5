# Unit tests of calib_drivers: transports, ring, families, discovery (label unit).
calib_add_gtest(drivers_unit_tests LABEL unit
  SOURCES transport_test.cpp ring_test.cpp wire_device_test.cpp text_stream_test.cpp packet_transport_test.cpp discovery_test.cpp
  LIBS calib_drivers)
target_include_directories(drivers_unit_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/../../../drivers)
add_subdirectory(families)
