# SPDX-License-Identifier: MIT
# Solver unit tests (label unit) and the Monte-Carlo studies (label study: thousands of solves each,
# seconds in an optimised build, minutes under a sanitizer, so CI's sanitizer stages leave them out).
calib_add_gtest(solver_unit_tests LABEL unit
  SOURCES test_model_gravity.cpp test_methods.cpp test_bad_inputs.cpp test_json.cpp
          test_static_detector.cpp test_csv.cpp test_no_crash.cpp test_floor.cpp test_verdict.cpp
          test_pipeline.cpp
  LIBS calib_solver calib_solver_sim calib_solver_io)
calib_add_gtest(solver_study_tests LABEL study TIMEOUT 300
  SOURCES test_efficiency.cpp test_floor_study.cpp
  LIBS calib_solver calib_solver_sim)
