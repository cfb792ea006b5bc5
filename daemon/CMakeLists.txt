# SPDX-License-Identifier: MIT
# The daemon's libraries, one per layer (docs/architecture.md §layers; lower never includes higher,
# checked by tests/contract/layering_check.py):
#   calib_runtime  event loop, worker executor
#   calib_signal   still detection (block statistics)
#   calib_store    SQLite persistence
#   calib_flash    the flash commit flow and its device adapter            (runtime, signal)
#   calib_session  the pose FSM                                            (flash, signal, runtime)
#   calib_pool     the device pool                                         (runtime)
#   calib_control  varlink server                                          (runtime)
#   calib_service  the io.calibd methods and the session registry          (all of the above)
#   calib_service_manager  systemd notifications and socket activation (main.cpp only)
# calib_core bundles them for tests and benchmarks; calibd is main.cpp on top.
add_subdirectory(solver)

add_library(calib_runtime STATIC runtime/src/event_loop.cpp runtime/src/worker_thread.cpp runtime/src/clock.cpp
  runtime/src/lanes.cpp)
target_include_directories(calib_runtime PUBLIC runtime/include)
target_link_libraries(calib_runtime PUBLIC calib_common Threads::Threads)
calib_target_defaults(calib_runtime)

add_library(calib_signal STATIC signal/src/still_detector.cpp)
target_include_directories(calib_signal PUBLIC signal/include)
target_link_libraries(calib_signal PUBLIC calib_drivers Eigen3::Eigen)
calib_target_defaults(calib_signal)

add_library(calib_store STATIC store/src/store.cpp store/src/store_events.cpp store/src/store_flash.cpp
  store/src/store_lock.cpp)
target_include_directories(calib_store PUBLIC store/include)
target_link_libraries(calib_store PUBLIC calib_solver nlohmann_json::nlohmann_json SQLite::SQLite3)
calib_target_defaults(calib_store)

add_library(calib_flash STATIC
  flash/src/calibration_value.cpp
  flash/src/verification.cpp
  flash/src/verification_window.cpp
  flash/src/commit_flow.cpp
  flash/src/device_commit_target.cpp
  flash/src/lost_record.cpp
  flash/src/host_calibration.cpp
  flash/src/board_fit.cpp)
target_include_directories(calib_flash PUBLIC flash/include)
target_link_libraries(calib_flash PUBLIC calib_runtime calib_signal calib_solver calib_drivers calib_proto
  Eigen3::Eigen nlohmann_json::nlohmann_json)
calib_target_defaults(calib_flash)

add_library(calib_session STATIC
  session/src/pose_plan.cpp
  session/src/pose_classifier.cpp
  session/src/session_types.cpp
  session/src/options_codec.cpp
  session/src/session_events.cpp
  session/src/session.cpp
  session/src/session_collect.cpp
  session/src/session_finish.cpp
  session/src/noise_watch.cpp)
target_include_directories(calib_session PUBLIC session/include)
target_link_libraries(calib_session PUBLIC calib_flash calib_signal calib_runtime calib_solver calib_drivers
  Eigen3::Eigen nlohmann_json::nlohmann_json PRIVATE fmt::fmt)
calib_target_defaults(calib_session)

add_library(calib_pool STATIC pool/src/device_pool.cpp)
target_include_directories(calib_pool PUBLIC pool/include)
target_link_libraries(calib_pool PUBLIC calib_runtime calib_drivers PRIVATE spdlog::spdlog)
calib_target_defaults(calib_pool)

add_subdirectory(control)

# The interface's error names, generated from the IDL (service/idl_errors.hpp.in).
set(CALIB_IDL ${PROJECT_SOURCE_DIR}/proto/control/io.calibd.varlink)
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${CALIB_IDL})
file(STRINGS ${CALIB_IDL} calib_idl_error_lines REGEX "^error [A-Za-z]+ \\(")
set(CALIB_IDL_ERROR_CONSTANTS "")
set(CALIB_IDL_ERROR_LIST "")
list(LENGTH calib_idl_error_lines CALIB_IDL_ERROR_COUNT)
foreach(line IN LISTS calib_idl_error_lines)
  string(REGEX REPLACE "^error ([A-Za-z]+) .*" "\\1" name "${line}")
  string(APPEND CALIB_IDL_ERROR_CONSTANTS "inline constexpr const char* k${name} = \"io.calibd.${name}\";\n")
  string(APPEND CALIB_IDL_ERROR_LIST "    k${name},\n")
endforeach()
configure_file(service/idl_errors.hpp.in ${CMAKE_CURRENT_BINARY_DIR}/generated/calib/service/idl_errors.hpp @ONLY)

find_package(yaml-cpp REQUIRED)
add_library(calib_service STATIC
  service/service_context.cpp
  service/event_json.cpp
  service/session_export.cpp
  service/export_kalibr.cpp
  service/history_methods.cpp
  service/session_registry.cpp
  service/device_methods.cpp
  service/session_methods.cpp
  service/session_start_checks.cpp
  service/device_busy.cpp
  service/flash_methods.cpp
  service/pending_restores.cpp
  service/calibd_service.cpp)
target_include_directories(calib_service PUBLIC service ${CMAKE_CURRENT_BINARY_DIR}/generated)
target_link_libraries(calib_service PUBLIC calib_session calib_store calib_pool calib_flash calib_control
  PRIVATE calib_solver yaml-cpp spdlog::spdlog fmt::fmt)
calib_target_defaults(calib_service)

add_library(calib_core INTERFACE)
target_link_libraries(calib_core INTERFACE calib_service calib_session calib_store calib_flash calib_pool
  calib_signal calib_runtime)

# sd-daemon: socket activation, readiness, watchdog (only main.cpp uses it).
add_library(calib_service_manager STATIC service_manager/service_manager.cpp)
target_include_directories(calib_service_manager PUBLIC service_manager)
target_link_libraries(calib_service_manager PUBLIC calib_common PRIVATE PkgConfig::LIBSYSTEMD)
calib_target_defaults(calib_service_manager)

add_executable(calibd main.cpp)
target_link_libraries(calibd PRIVATE calib_service calib_service_manager CLI11::CLI11 spdlog::spdlog)
calib_target_defaults(calibd)
