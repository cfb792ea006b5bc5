// Static-interval detection on synthetic recordings: finds every still pose with correct
// statistics, adapts to the noise level, splits at sample gaps and honours min duration.
#include <gtest/gtest.h>

#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "synthetic_recording.hpp"

namespace calib::solver {
namespace {

constexpr double kG = 9.80665;

solver_sim::Truth truth() {
  std::mt19937_64 rng(3);
  solver_sim::TruthSpread s;
  s.units_per_g = 16384;
  return solver_sim::random_truth(rng, s, kG);
}

TEST(StaticDetector, FindsEveryPoseAtAnyNoiseLevel) {
  const auto dirs = solver_sim::pose_plan(18);
  for (double noise : {2.0, 20.0, 200.0}) {  // counts per sample
    const auto rec = solver_test::make_recording(truth(), dirs, kG, noise, 100, 4.0, 1.5, 5);
    auto rep = detect_static(rec, {});
    ASSERT_TRUE(rep.has_value()) << rep.error().message;
    ASSERT_EQ(rep->poses.size(), dirs.size()) << "noise " << noise;
    EXPECT_NEAR(rep->noise_variance, 3 * noise * noise, 0.3 * 3 * noise * noise);
    const Eigen::Matrix3d m = truth().k.inverse();
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const auto& p = rep->poses[i];
      const Eigen::Vector3d expected = m * (kG * dirs[i]) + truth().b;
      EXPECT_LT((p.mean - expected).norm(), 6.0 * noise / std::sqrt(p.n)) << i;
      EXPECT_NEAR(p.cov.trace(), 3 * noise * noise, 0.4 * 3 * noise * noise);
      EXPECT_GE(p.t_end_s - p.t_start_s, 1.0);
      EXPECT_LT(p.t_end_s - p.t_start_s, 4.3);  // may reach into the slow start of the turn
    }
  }
}

TEST(StaticDetector, MinimumDurationDropsShortPoses) {
  const auto rec = solver_test::make_recording(truth(), solver_sim::pose_plan(6), kG, 5.0, 100, 1.6, 1.0, 6);
  StaticDetectorOptions opt;
  opt.min_still_s = 0.5;
  EXPECT_EQ(detect_static(rec, opt)->poses.size(), 6u);
  opt.min_still_s = 2.0;
  EXPECT_EQ(detect_static(rec, opt)->poses.size(), 0u);
  EXPECT_FALSE(detect_static_intervals(rec, opt).has_value());
}

TEST(StaticDetector, NoIntervalSpansASampleGap) {
  auto rec = solver_test::make_recording(truth(), solver_sim::pose_plan(6), kG, 5.0, 100, 8.0, 1.0, 7);
  // Remove 1 s in the middle of the first pose: a gap.
  for (std::size_t i = 400; i < rec.t_s.size(); ++i) rec.t_s[i] += 1.0;
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->gaps, 1);
  EXPECT_EQ(rep->poses.size(), 7u);
  EXPECT_LT(rep->poses[0].t_end_s, 4.0);
  EXPECT_GT(rep->poses[1].t_start_s, 5.0);
}

TEST(StaticDetector, RejectsNonIncreasingTime) {
  auto rec = solver_test::make_recording(truth(), solver_sim::pose_plan(6), kG, 5.0, 100, 3.0, 1.0, 8);
  rec.t_s[50] = rec.t_s[49];
  EXPECT_EQ(detect_static(rec, {}).error().code, ErrorCode::kInvalidArgument);
}

TEST(StaticDetector, AveragesTemperature) {
  auto rec = solver_test::make_recording(truth(), solver_sim::pose_plan(6), kG, 5.0, 100, 3.0, 1.0, 9);
  for (std::size_t i = 0; i < rec.t_s.size(); ++i) rec.temp_c.push_back(20.0 + rec.t_s[i]);
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value());
  for (const auto& p : rep->poses) EXPECT_NEAR(p.temp_c, 20.0 + 0.5 * (p.t_start_s + p.t_end_s), 0.05);
}

TEST(StaticDetector, EndToEndCalibratesASimulatedRecording) {
  const auto t = truth();
  const auto rec = solver_test::make_recording(t, solver_sim::pose_plan(18), kG, 20.0, 100, 4.0, 1.5, 10);
  auto poses = detect_static_intervals(rec, {});
  ASSERT_TRUE(poses.has_value());
  SolveOptions opt;
  opt.quantum_units = 1.0;
  opt.nominal_units_per_g = 16384;
  auto r = solve(*poses, opt);
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_TRUE(r->accepted);
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(r->bias(i), t.b(i), 5 * r->bias_std(i));
}

}  // namespace
}  // namespace calib::solver
