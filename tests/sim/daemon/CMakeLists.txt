# SPDX-License-Identifier: MIT
# Sim tests of calibd with the real mock_device, calibd and calibctl binaries (label sim).
function(calib_daemon_sim_test name source)
  calib_add_gtest(${name} LABEL sim TIMEOUT 600
    SOURCES ${source}
    LIBS nlohmann_json::nlohmann_json SQLite::SQLite3)
  add_dependencies(${name} mock_device calibd calibctl)
  target_compile_definitions(${name} PRIVATE
    CALIB_MOCK_DEVICE="$<TARGET_FILE:mock_device>"
    CALIB_CALIBD="$<TARGET_FILE:calibd>"
    CALIB_CALIBCTL="$<TARGET_FILE:calibctl>")
endfunction()

calib_daemon_sim_test(daemon_sim_tests daemon_sim_test.cpp)
calib_daemon_sim_test(flash_commit_sim_tests flash_commit_sim_test.cpp)
calib_daemon_sim_test(session_control_sim_tests session_control_sim_test.cpp)
calib_daemon_sim_test(operator_sim_tests operator_sim_test.cpp)
calib_daemon_sim_test(store_reliability_sim_tests store_reliability_sim_test.cpp)
calib_daemon_sim_test(shutdown_clock_sim_tests shutdown_clock_sim_test.cpp)

# LD_PRELOAD shim that steps calibd's wall clock (and only that) for the clock tests.
add_library(wall_clock_shift SHARED wall_clock_shift.c)
target_link_libraries(wall_clock_shift PRIVATE ${CMAKE_DL_LIBS})
add_dependencies(shutdown_clock_sim_tests wall_clock_shift)
target_compile_definitions(shutdown_clock_sim_tests PRIVATE CALIB_WALL_SHIFT_LIB="$<TARGET_FILE:wall_clock_shift>")
calib_daemon_sim_test(prompts_sim_tests prompts_sim_test.cpp)
calib_daemon_sim_test(access_sim_tests access_sim_test.cpp)
calib_daemon_sim_test(refused_specs_sim_tests refused_specs_sim_test.cpp)
calib_daemon_sim_test(faults_sim_tests faults_sim_test.cpp)
calib_daemon_sim_test(report_sim_tests report_sim_test.cpp)
target_link_libraries(report_sim_tests PRIVATE fmt::fmt)
calib_daemon_sim_test(host_side_sim_tests host_side_sim_test.cpp)
calib_daemon_sim_test(mavlink_write_faults_sim_tests mavlink_write_faults_sim_test.cpp)
calib_daemon_sim_test(ximu3_write_sim_tests ximu3_write_sim_test.cpp)
calib_daemon_sim_test(witmotion_session_sim_tests witmotion_session_sim_test.cpp)
calib_daemon_sim_test(text_stream_unrecognised_sim_tests text_stream_unrecognised_sim_test.cpp)
calib_daemon_sim_test(stream_elsewhere_sim_tests stream_elsewhere_sim_test.cpp)
calib_daemon_sim_test(discovery_sim_tests discovery_sim_test.cpp)
