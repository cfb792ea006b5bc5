# calib_core: solver, session, control (varlink), store (SQLite), flash commit. calibd: the daemon.
add_subdirectory(solver)
if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/control/CMakeLists.txt)
  add_subdirectory(control)
endif()

# Session FSM, store and flash write-back: no dependency on the control plane.
add_library(calib_core STATIC
  session/src/pose_plan.cpp
  session/src/still_detector.cpp
  session/src/pose_classifier.cpp
  session/src/session_types.cpp
  session/src/verification_window.cpp
  session/src/session.cpp
  store/src/store.cpp
  flash/src/record_convert.cpp
  flash/src/write_back.cpp)
target_include_directories(calib_core PUBLIC session/include store/include flash/include)
target_link_libraries(calib_core PUBLIC calib_solver calib_drivers calib_proto Eigen3::Eigen
  nlohmann_json::nlohmann_json SQLite::SQLite3 spdlog::spdlog fmt::fmt Threads::Threads)
calib_target_defaults(calib_core)

# The io.calibd service, the worker thread and the daemon need the control engineer's
# event loop and varlink server.
if(TARGET calib_control)
  target_sources(calib_core PRIVATE
    session/src/worker_thread.cpp
    session/src/device_pool.cpp
    control/calibd_service.cpp)
  target_link_libraries(calib_core PUBLIC calib_control)
  target_include_directories(calib_core PUBLIC control)

  add_executable(calibd main.cpp)
  target_link_libraries(calibd PRIVATE calib_core CLI11::CLI11)
  calib_target_defaults(calibd)
endif()
