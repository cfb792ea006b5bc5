# Contract tests (label "contract"): messages on a real Unix socket checked against
# proto/control/io.calibd.varlink and the server's framing/security rules, and calibctl's
# commands against a scripted io.calibd.
if(TARGET calib_control)
  calib_add_gtest(contract_varlink LABEL contract
    SOURCES
      interface_contract_test.cpp
      framing_contract_test.cpp
      security_contract_test.cpp
      ${PROJECT_SOURCE_DIR}/tools/calibctl/varlink_client.cpp
    LIBS calib_control
    TIMEOUT 120)
  target_include_directories(contract_varlink PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)

  if(TARGET calibctl)
    calib_add_gtest(contract_calibctl LABEL contract
      SOURCES
        calibctl_contract_test.cpp
        ${PROJECT_SOURCE_DIR}/tools/calibctl/varlink_client.cpp
      LIBS calib_control
      TIMEOUT 120)
    target_include_directories(contract_calibctl PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)
    add_dependencies(contract_calibctl calibctl)
  endif()

  # The real daemon with a mock device over a pty, checked against the interface.
  if(TARGET calibd AND TARGET mock_device)
    calib_add_gtest(contract_calibd LABEL contract
      SOURCES
        calibd_contract_test.cpp
        ${PROJECT_SOURCE_DIR}/tools/calibctl/varlink_client.cpp
        ${PROJECT_SOURCE_DIR}/tools/calibctl/daemon_rig.cpp
      LIBS calib_control
      TIMEOUT 180)
    target_include_directories(contract_calibd PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)
    add_dependencies(contract_calibd calibd mock_device)
  endif()
endif()
