# Sim tests of calibd with the real mock_device, calibd and calibctl binaries (label sim).
if(TARGET mock_device AND TARGET calibd AND TARGET calibctl)
  calib_add_gtest(daemon_sim_tests LABEL sim TIMEOUT 600
    SOURCES daemon_sim_test.cpp
    LIBS nlohmann_json::nlohmann_json)
  add_dependencies(daemon_sim_tests mock_device calibd calibctl)
  target_compile_definitions(daemon_sim_tests PRIVATE
    CALIB_MOCK_DEVICE="$<TARGET_FILE:mock_device>"
    CALIB_CALIBD="$<TARGET_FILE:calibd>"
    CALIB_CALIBCTL="$<TARGET_FILE:calibctl>")
endif()
