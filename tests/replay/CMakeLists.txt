# SPDX-License-Identifier: MIT
# Replay tests (label replay): the solver on real recordings in tests/fixtures/real.
calib_add_gtest(solver_replay_tests LABEL replay
  SOURCES replay_real_test.cpp replay_wrong_calibration_test.cpp
  LIBS calib_solver calib_solver_io)
add_dependencies(solver_replay_tests calibctl)
