# SPDX-License-Identifier: MIT
# Unit tests of the pure family protocol codecs (label unit).
calib_add_gtest(family_protocol_tests LABEL unit
  SOURCES mavlink_test.cpp x_imu3_test.cpp witmotion_test.cpp text_layouts_test.cpp garbage_test.cpp
          text_stream_pty_test.cpp
  LIBS calib_drivers)
target_include_directories(family_protocol_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/..)

# The family simulators of mock_device through real ptys, checked with the driver-side
# codecs above (label sim).
calib_add_gtest(family_sim_tests LABEL sim TIMEOUT 120
  SOURCES mavlink_sim_test.cpp ximu3_sim_test.cpp witmotion_sim_test.cpp probe_sim_test.cpp
  LIBS calib_family_protocols calib_mock_sim_harness Eigen3::Eigen)
target_include_directories(family_sim_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim/mock)
add_dependencies(family_sim_tests mock_device)

# The family device classes on their simulators over real ptys, opened through the probe
# chain (label sim).
calib_add_gtest(family_device_tests LABEL sim TIMEOUT 120
  SOURCES ximu3_device_test.cpp ximu3_write_test.cpp witmotion_device_test.cpp mavlink_device_test.cpp
  LIBS calib_drivers calib_mock_sim_harness Eigen3::Eigen)
target_include_directories(family_device_tests PRIVATE ${PROJECT_SOURCE_DIR}/tests/sim/mock)
add_dependencies(family_device_tests mock_device)
