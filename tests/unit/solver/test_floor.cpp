// SPDX-License-Identifier: MIT
// Per-pose error floor σ_p (error_floor.hpp): σ_p = 0 gives the count-weighted estimator exactly, and
// a 1 mg floor is estimated, reported and warned about. The coverage and weighting studies are
// test_floor_study.cpp (label study).
#include <gtest/gtest.h>

#include "calib/solver/solve.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver {
namespace {

TEST(ErrorFloor, ZeroFloorIsTheCountWeightedFit) {
  std::mt19937_64 rng(2);
  const auto t = solver_sim::random_truth(rng, {}, 9.80665);
  const auto dirs = solver_sim::pose_plan(18);
  // White-noise poses: where the floor estimate is 0 (about half the runs) nothing changes.
  int zero = 0;
  for (unsigned seed = 0; seed < 20; ++seed) {
    std::mt19937_64 r2(seed);
    const auto poses = solver_sim::simulate(t, dirs, 9.80665, 0.003, 200, r2, false);
    SolveOptions with, without;
    without.estimate_floor = false;
    auto a = solve(poses, with);
    auto b = solve(poses, without);
    ASSERT_TRUE(a && b);
    if (a->error_floor_mg > 0.0) continue;
    ++zero;
    EXPECT_EQ(a->matrix, b->matrix);
    EXPECT_EQ(a->bias, b->bias);
    EXPECT_EQ(a->bias_std, b->bias_std);
  }
  EXPECT_GE(zero, 5);
}

TEST(ErrorFloor, ReportedInResult) {
  std::mt19937_64 rng(4);
  const auto t = solver_sim::random_truth(rng, {}, 9.80665);
  const auto dirs = solver_sim::pose_plan(26);
  const auto poses =
      solver_sim::simulate(t, dirs, 9.80665, 0.003, std::vector<int>(26, 500), 1.0 * kMgMps2, rng, false);
  auto r = solve(poses, {});
  ASSERT_TRUE(r.has_value());
  EXPECT_TRUE(r->accepted) << (r->reasons.empty() ? "" : r->reasons.front().detail);
  EXPECT_TRUE(r->error_floor_significant);
  EXPECT_GT(r->error_floor_mg, 0.5);
  EXPECT_LT(r->error_floor_mg, 1.6);
  EXPECT_GT(r->predicted_error_mg, r->error_floor_mg);
  EXPECT_LT(r->predicted_error_mg, kDefaultToleranceMg);
  bool warned = false;
  for (const auto& w : r->warnings) warned = warned || w.code == "residual_above_noise";
  EXPECT_TRUE(warned);
}

}  // namespace
}  // namespace calib::solver
