// SPDX-License-Identifier: MIT
// The verdict on simulated consumer-grade sensors (1 mg per-pose floor, 3 mg sample noise):
// correct calibrations are accepted, wrong ones rejected with the right reason — a mislabelled
// pose (pose_outlier), a saturated axis (pose_saturated), a calibration whose scale is off by
// 2 % checked against new poses (calibration_mismatch), a tolerance tighter than the data allows
// (predicted_error_high).
#include <gtest/gtest.h>

#include "calib/solver/gravity.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/verify.hpp"
#include "calib/solver_sim/simulate.hpp"

namespace calib::solver {
namespace {

struct Consumer {
  solver_sim::Truth truth;
  std::vector<PoseWindow> poses;
};

Consumer consumer(unsigned seed, bool directions, double units_per_g = 1.0) {
  std::mt19937_64 rng(seed);
  solver_sim::TruthSpread s;
  s.units_per_g = units_per_g;
  s.full = directions;
  Consumer c;
  c.truth = solver_sim::random_truth(rng, s, kStandardGravityMps2);
  const auto dirs = solver_sim::pose_plan(26);
  c.poses = solver_sim::simulate(c.truth, dirs, kStandardGravityMps2, 0.003 * units_per_g,
                                 std::vector<int>(dirs.size(), 300), 1.0 * kMgMps2, rng, directions);
  return c;
}

bool has(const std::vector<Reason>& rs, const std::string& code) {
  for (const auto& r : rs)
    if (r.code == code) return true;
  return false;
}

TEST(Verdict, CorrectConsumerCalibrationsAreAccepted) {
  for (unsigned seed = 0; seed < 10; ++seed) {
    SolveOptions self;
    auto a = solve(consumer(seed, false).poses, self);
    ASSERT_TRUE(a.has_value());
    EXPECT_TRUE(a->accepted) << seed << " " << (a->reasons.empty() ? "" : a->reasons.front().detail);
    SolveOptions known;
    known.model = Model::kM12;
    known.method = Method::kKnown;
    auto b = solve(consumer(seed, true).poses, known);
    ASSERT_TRUE(b.has_value());
    EXPECT_TRUE(b->accepted) << seed << " " << (b->reasons.empty() ? "" : b->reasons.front().detail);
  }
}

TEST(Verdict, MislabelledPoseIsAnOutlier) {
  Consumer c = consumer(3, true);
  c.poses[7].gravity_dir = c.poses[8].gravity_dir;  // the operator confirmed the wrong pose
  SolveOptions o;
  o.model = Model::kM12;
  o.method = Method::kKnown;
  auto r = solve(c.poses, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->accepted);
  ASSERT_TRUE(has(r->reasons, "pose_outlier"));
  EXPECT_GT(r->poses[7].z, r->outlier_z_bound);
  for (std::size_t i = 0; i < r->poses.size(); ++i) {
    if (i != 7) {
      EXPECT_LT(r->poses[i].z, r->outlier_z_bound) << i;
    }
  }
}

TEST(Verdict, SaturatedAxisIsRejected) {
  Consumer c = consumer(4, false, 16384.0);  // counts, ±2 g range
  for (auto& p : c.poses)
    if (p.mean(2) > 0.9 * 16384) p.mean(2) = 32767;  // the z axis clipped on its +g poses
  SolveOptions o;
  o.quantum_units = 1.0;
  o.nominal_units_per_g = 16384;
  o.range_units = 32768;
  auto r = solve(c.poses, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->accepted);
  EXPECT_TRUE(has(r->reasons, "pose_saturated"));
}

TEST(Verdict, ScaleOffByTwoPercentFailsVerification) {
  auto r = solve(consumer(5, false).poses, {});
  ASSERT_TRUE(r.has_value());
  ASSERT_TRUE(r->accepted);
  // New poses of the same sensor (same truth, other noise): the right calibration fits them.
  std::mt19937_64 rng(99);
  const Consumer first = consumer(5, false);
  const auto check = solver_sim::simulate(first.truth, solver_sim::pose_plan(18), kStandardGravityMps2, 0.003,
                                          std::vector<int>(18, 300), 1.0 * kMgMps2, rng, false);
  auto good = verify_calibration(*r, check, kStandardGravityMps2, kDefaultToleranceMg);
  ASSERT_TRUE(good.has_value());
  EXPECT_TRUE(good->accepted) << good->max_abs_mg;
  CalibrationResult wrong = *r;
  wrong.matrix.row(1) *= 1.02;  // y scale 2 % off
  auto bad = verify_calibration(wrong, check, kStandardGravityMps2, kDefaultToleranceMg);
  ASSERT_TRUE(bad.has_value());
  EXPECT_FALSE(bad->accepted);
  EXPECT_TRUE(has(bad->reasons, "calibration_mismatch"));
  EXPECT_GT(bad->max_abs_mg, 15.0);
}

TEST(Verdict, ToleranceTighterThanTheFloorRejects) {
  SolveOptions o;
  o.tolerance_mg = 0.5;  // below the 1 mg per-pose floor
  auto r = solve(consumer(6, false).poses, o);
  ASSERT_TRUE(r.has_value());
  EXPECT_FALSE(r->accepted);
  EXPECT_TRUE(has(r->reasons, "predicted_error_high"));
  EXPECT_DOUBLE_EQ(r->tolerance_mg, 0.5);
}

}  // namespace
}  // namespace calib::solver
