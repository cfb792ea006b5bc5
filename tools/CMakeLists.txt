# calibctl: operator/rig client (daemon_commands*) and offline tools (offline_commands*).
add_executable(calibctl
  calibctl/main.cpp
  calibctl/offline_commands.cpp
  calibctl/daemon_commands.cpp)
target_include_directories(calibctl PRIVATE calibctl)
target_link_libraries(calibctl PRIVATE calib_proto CLI11::CLI11 nlohmann_json::nlohmann_json fmt::fmt)
calib_target_defaults(calibctl)
