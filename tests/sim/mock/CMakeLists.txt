# SPDX-License-Identifier: MIT
# Sim tests of the real mock_device binary over ptys and Unix sockets (label sim).
add_library(calib_mock_sim_harness STATIC mock_harness.cpp)
target_include_directories(calib_mock_sim_harness PUBLIC .)
target_link_libraries(calib_mock_sim_harness PUBLIC calib_proto nlohmann_json::nlohmann_json Eigen3::Eigen)
target_compile_definitions(calib_mock_sim_harness PRIVATE CALIB_BINARY_DIR="${PROJECT_BINARY_DIR}")
calib_target_defaults(calib_mock_sim_harness)

calib_add_gtest(mock_device_sim_test LABEL sim TIMEOUT 300
  SOURCES mock_device_sim_test.cpp
  LIBS calib_mock_sim_harness)
add_dependencies(mock_device_sim_test mock_device)
