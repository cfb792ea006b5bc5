# SPDX-License-Identifier: MIT
# Unit tests of calibd's session, store and flash modules (label: unit).
calib_add_gtest(daemon_unit_tests LABEL unit
  SOURCES
    test_pose_plan.cpp
    test_still_detector.cpp
    test_pose_classifier.cpp
    test_session.cpp
    test_store.cpp
    test_flash.cpp
    test_idl_names.cpp
    test_export.cpp
    test_history.cpp
    test_options_codec.cpp
    test_host_calibration.cpp
  LIBS calib_core yaml-cpp)

# runtime and control: event loop, device lanes, the socket's role rule, calibctl's varlink client and UI pieces.
calib_add_gtest(control_unit_test LABEL unit
  SOURCES
    control_event_loop_test.cpp
    runtime_lanes_test.cpp
    control_varlink_client_test.cpp
    control_calibctl_ui_test.cpp
    control_peer_access_test.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/daemon_rig.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/ui_args.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/ui_events.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/ui_render.cpp
  LIBS calib_control calib_client fmt::fmt
  TIMEOUT 60)
target_include_directories(control_unit_test PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)

# calibctl's report, history and resolve pieces (pure functions; the solver for resolve).
calib_add_gtest(calibctl_report_unit_tests LABEL unit
  SOURCES
    calibctl_report_test.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/report_model.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/report_svg.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/report_device.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/report_html.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/history_text.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/resolve.cpp
    ${PROJECT_SOURCE_DIR}/tools/calibctl/ui_render.cpp
  LIBS calib_solver calib_common nlohmann_json::nlohmann_json fmt::fmt Eigen3::Eigen)
target_include_directories(calibctl_report_unit_tests PRIVATE ${PROJECT_SOURCE_DIR}/tools/calibctl)
