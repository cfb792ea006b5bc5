# SPDX-License-Identifier: MIT
# Unit tests of the pure family protocol codecs (label unit).
calib_add_gtest(family_protocol_tests LABEL unit
  SOURCES mavlink_test.cpp x_imu3_test.cpp witmotion_test.cpp text_layouts_test.cpp
  LIBS calib_family_protocols calib_drivers)
