# SPDX-License-Identifier: MIT
# calib_client: the blocking varlink client that calibctl, the tests and tools share.
add_library(calib_client STATIC client/src/varlink_client.cpp)
target_include_directories(calib_client PUBLIC client/include)
target_link_libraries(calib_client PUBLIC calib_common nlohmann_json::nlohmann_json)
calib_target_defaults(calib_client)

# calibctl: operator/rig client (daemon_commands*) and offline tools (offline_commands*).
add_executable(calibctl
  calibctl/main.cpp
  calibctl/offline_commands.cpp
  calibctl/offline_check.cpp
  calibctl/offline_input.cpp
  calibctl/offline_text.cpp
  calibctl/daemon_commands.cpp
  calibctl/daemon_common.cpp
  calibctl/daemon_calibrate.cpp
  calibctl/daemon_follow.cpp
  calibctl/daemon_sessions.cpp
  calibctl/daemon_watch.cpp
  calibctl/daemon_rig.cpp
  calibctl/daemon_report.cpp
  calibctl/history_text.cpp
  calibctl/report_model.cpp
  calibctl/report_svg.cpp
  calibctl/report_device.cpp
  calibctl/report_html.cpp
  calibctl/resolve.cpp
  calibctl/ui_args.cpp
  calibctl/ui_events.cpp
  calibctl/ui_render.cpp)
target_include_directories(calibctl PRIVATE calibctl)
target_link_libraries(calibctl PRIVATE calib_client calib_proto calib_solver calib_solver_io CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
target_compile_definitions(calibctl PRIVATE CALIBCTL_VERSION="${PROJECT_VERSION}")
calib_target_defaults(calibctl)
