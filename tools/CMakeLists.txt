# calibctl: operator/rig client (daemon_commands*) and offline tools (offline_commands*).
add_executable(calibctl
  calibctl/main.cpp
  calibctl/offline_commands.cpp
  calibctl/offline_input.cpp
  calibctl/offline_text.cpp
  calibctl/daemon_commands.cpp
  calibctl/daemon_common.cpp
  calibctl/daemon_calibrate.cpp
  calibctl/daemon_watch.cpp
  calibctl/daemon_rig.cpp
  calibctl/varlink_client.cpp
  calibctl/ui_args.cpp
  calibctl/ui_events.cpp
  calibctl/ui_render.cpp)
target_include_directories(calibctl PRIVATE calibctl)
target_link_libraries(calibctl PRIVATE calib_proto calib_solver calib_solver_io CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
calib_target_defaults(calibctl)
