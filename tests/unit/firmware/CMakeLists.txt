# SPDX-License-Identifier: MIT
# Firmware calibration store: power cut at every operation, torn modes, program units.
calib_add_gtest(firmware_cal_store_test LABEL unit
  SOURCES cal_store_test.cpp
  LIBS calib_mock_flash calib_firmware)
