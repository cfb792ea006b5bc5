# SPDX-License-Identifier: MIT
# calib_solver: models, methods, uncertainty, acceptance, static detection (no I/O).
add_library(calib_solver STATIC
  src/names.cpp
  src/model.cpp
  src/gravity.cpp
  src/crlb.cpp
  src/fit_common.cpp
  src/fit_closed_form.cpp
  src/fit_ceres.cpp
  src/validate.cpp
  src/uncertainty.cpp
  src/error_floor.cpp
  src/predicted_error.cpp
  src/model_advice.cpp
  src/acceptance.cpp
  src/dispatch.cpp
  src/lopo.cpp
  src/solve.cpp
  src/result_json.cpp
  src/static_detector.cpp
  src/verify.cpp)
target_include_directories(calib_solver PUBLIC include)
target_link_libraries(calib_solver PUBLIC calib_common Eigen3::Eigen nlohmann_json::nlohmann_json
  PRIVATE Ceres::ceres fmt::fmt)
calib_target_defaults(calib_solver)

# calib_solver_io: file input for the offline tools (kept out of the pure solver).
add_library(calib_solver_io STATIC io/src/csv_recording.cpp io/src/csv_header.cpp)
target_include_directories(calib_solver_io PUBLIC io/include)
target_link_libraries(calib_solver_io PUBLIC calib_solver PRIVATE fmt::fmt)
calib_target_defaults(calib_solver_io)

# calib_solver_sim: simulated poses with known truth (tests, efficiency study).
add_library(calib_solver_sim STATIC sim/src/simulate.cpp sim/src/efficiency.cpp)
target_include_directories(calib_solver_sim PUBLIC sim/include)
target_link_libraries(calib_solver_sim PUBLIC calib_solver)
calib_target_defaults(calib_solver_sim)
