# SPDX-License-Identifier: MIT
# Sim tests of calib_drivers against the real mock_device binary (label sim).
if(TARGET mock_device)
  calib_add_gtest(drivers_sim_tests LABEL sim
    SOURCES wire_vs_mock_test.cpp
    LIBS calib_drivers)
  add_dependencies(drivers_sim_tests mock_device)
  target_compile_definitions(drivers_sim_tests PRIVATE CALIB_MOCK_DEVICE="$<TARGET_FILE:mock_device>")
endif()
