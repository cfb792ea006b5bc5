# SPDX-License-Identifier: MIT
# Contract tests (label "contract"): messages on a real Unix socket checked against
# proto/control/io.calibd.varlink and the server's framing/security rules, and calibctl's
# commands against a scripted io.calibd.
calib_add_gtest(contract_varlink LABEL contract
  SOURCES
    interface_contract_test.cpp
    framing_contract_test.cpp
    security_contract_test.cpp
  LIBS calib_control calib_client
  TIMEOUT 120)
target_include_directories(contract_varlink PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)

calib_add_gtest(contract_calibctl LABEL contract
  SOURCES
    calibctl_contract_test.cpp
  LIBS calib_control calib_client
  TIMEOUT 120)
target_include_directories(contract_calibctl PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)
add_dependencies(contract_calibctl calibctl)

# calibctl's start-up: the shared libraries it loads (the lean offline path of issue 10).
calib_add_gtest(contract_calibctl_startup LABEL contract
  SOURCES calibctl_startup_test.cpp
  TIMEOUT 30)
add_dependencies(contract_calibctl_startup calibctl)

# The real daemon with a mock device over a pty, checked against the interface.
calib_add_gtest(contract_calibd LABEL contract
  SOURCES
    calibd_contract_test.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/daemon_rig.cpp
  LIBS calib_control calib_client
  TIMEOUT 180)
target_include_directories(contract_calibd PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)
add_dependencies(contract_calibd calibd mock_device)

# Hostile and absurd devices (issue 13): the real mock, calibd and calibctl.
calib_add_gtest(contract_hostile_device LABEL contract
  SOURCES hostile_device_test.cpp
  LIBS calib_control calib_client
  TIMEOUT 120)
target_include_directories(contract_hostile_device PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)
add_dependencies(contract_hostile_device calibd mock_device calibctl)

# The daemon's include layering (docs/architecture.md §layers).
find_package(Python3 COMPONENTS Interpreter REQUIRED)
add_test(NAME daemon_layering COMMAND Python3::Interpreter ${CMAKE_CURRENT_SOURCE_DIR}/layering_check.py ${PROJECT_SOURCE_DIR})
set_tests_properties(daemon_layering PROPERTIES LABELS unit TIMEOUT 30)
