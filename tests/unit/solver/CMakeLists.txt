# SPDX-License-Identifier: MIT
# Solver unit tests (label unit). The efficiency study is its own executable (≈ seconds).
calib_add_gtest(solver_unit_tests LABEL unit
  SOURCES test_model_gravity.cpp test_methods.cpp test_bad_inputs.cpp test_json.cpp
          test_static_detector.cpp test_csv.cpp test_no_crash.cpp test_floor.cpp test_verdict.cpp
  LIBS calib_solver calib_solver_sim calib_solver_io)
calib_add_gtest(solver_efficiency_tests LABEL unit TIMEOUT 120
  SOURCES test_efficiency.cpp
  LIBS calib_solver calib_solver_sim)
