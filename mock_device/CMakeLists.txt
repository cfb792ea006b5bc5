# SPDX-License-Identifier: MIT
# mock_device: a simulated IMU speaking the wire protocol over a pseudo-terminal.

# calib_mock_flash: the simulated NOR flash (also used by the firmware store tests).
add_library(calib_mock_flash STATIC src/nor_flash.cpp)
target_include_directories(calib_mock_flash PUBLIC src)
target_link_libraries(calib_mock_flash PUBLIC calib_firmware calib_proto)
calib_target_defaults(calib_mock_flash)

# calib_mock: every module of the simulated calibd-wire device except the application (unit-tested directly).
add_library(calib_mock STATIC
  src/truth_model.cpp
  src/noise.cpp
  src/sensor.cpp
  src/rig.cpp
  src/rig_server.cpp
  src/firmware.cpp
  src/faults.cpp
  src/pty_endpoint.cpp
  src/traffic_log.cpp
  src/sim_device.cpp
  src/replay_device.cpp
  src/stats_writer.cpp
  src/options.cpp)
target_include_directories(calib_mock PUBLIC src)
target_link_libraries(calib_mock PUBLIC calib_mock_flash calib_proto calib_firmware
  Eigen3::Eigen nlohmann_json::nlohmann_json CLI11::CLI11)
calib_target_defaults(calib_mock)

# calib_mock_families: simulators of third-party devices (--family), written from
# docs/device-protocols facts with their own device-side codecs.
add_library(calib_mock_families STATIC
  src/families/family_sim.cpp
  src/families/ximu3_sim.cpp
  src/families/mavlink_sim_wire.cpp
  src/families/mavlink_sim.cpp
  src/families/witmotion_sim.cpp
  src/families/family_app.cpp)
target_include_directories(calib_mock_families PUBLIC src)
target_link_libraries(calib_mock_families PUBLIC calib_mock)
calib_target_defaults(calib_mock_families)

# The application (mock_app.cpp: one calibd-wire rig or a family simulator) sits above both libraries.
add_executable(mock_device src/main.cpp src/mock_app.cpp)
target_link_libraries(mock_device PRIVATE calib_mock calib_mock_families)
calib_target_defaults(mock_device)
