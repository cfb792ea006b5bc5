# SPDX-License-Identifier: MIT
# mock_device modules: truth, noise, sensor, firmware handler, rig, faults, log, flash.
calib_add_gtest(mock_unit_test LABEL unit
  SOURCES truth_noise_sensor_test.cpp firmware_test.cpp rig_faults_log_test.cpp
  LIBS calib_mock)
