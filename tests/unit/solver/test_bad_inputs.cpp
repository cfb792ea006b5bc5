// SPDX-License-Identifier: MIT
// No input crashes or yields an accepted result when it should not: empty recording, one pose,
// NaNs, constant data, an axis pegged at saturation, a recording that never stands still,
// badly spread poses, n = 0 — each gets a clear error or a rejected verdict with reasons.
#include <gtest/gtest.h>

#include <cmath>

#include "calib/solver/gravity.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "calib/solver_sim/simulate.hpp"
#include "synthetic_recording.hpp"

namespace calib::solver {
namespace {

// Full offline path: recording → static intervals → solve. Returns the error or the result.
Result<CalibrationResult> solve_recording(const Recording& rec, const SolveOptions& opt,
                                          StaticDetectorOptions det = {}) {
  auto poses = detect_static_intervals(rec, det);
  if (!poses) return std::unexpected(poses.error());
  return solve(*poses, opt);
}

solver_sim::Truth random_device_truth() {
  std::mt19937_64 rng(1);
  return solver_sim::random_truth(rng, {}, kStandardGravityMps2);
}

TEST(BadInputs, EmptyRecordingIsAnError) {
  Recording rec;
  auto r = solve_recording(rec, {});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData);
  EXPECT_FALSE(solve({}, {}).has_value());
}

TEST(BadInputs, OnePoseIsAnError) {
  const auto rec = solver_test::make_recording(random_device_truth(), {Eigen::Vector3d::UnitZ()}, kStandardGravityMps2,
                                               0.003, 100, 10, 1, 1);
  auto r = solve_recording(rec, {});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData);
  EXPECT_NE(r.error().message.find("needs at least 9 poses, got 1"), std::string::npos) << r.error().message;
}

TEST(BadInputs, NanSampleIsAnErrorNamingTheSample) {
  auto rec = solver_test::make_recording(random_device_truth(), solver_sim::pose_plan(12), kStandardGravityMps2, 0.003,
                                         100, 3, 1, 2);
  rec.accel[1234](1) = std::nan("");
  auto r = solve_recording(rec, {});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(r.error().message.find("1234"), std::string::npos);
  // NaN straight into the solver is refused too.
  std::mt19937_64 rng(3);
  auto poses = solver_sim::simulate(random_device_truth(), solver_sim::pose_plan(12), kStandardGravityMps2, 0.003, 200,
                                    rng, false);
  poses[3].mean(0) = std::nan("");
  EXPECT_EQ(solve(poses, {}).error().code, ErrorCode::kInvalidArgument);
  poses[3].mean(0) = 0.0;
  poses[4].cov(1, 1) = INFINITY;
  EXPECT_FALSE(solve(poses, {}).has_value());
}

TEST(BadInputs, ConstantDataIsAnError) {
  Recording rec;
  for (int i = 0; i < 5000; ++i) {
    rec.t_s.push_back(0.01 * i);
    rec.accel.emplace_back(100.0, 200.0, 16000.0);
  }
  auto r = solve_recording(rec, {});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData);
  // Many identical poses handed to the solver directly.
  std::vector<PoseWindow> same(12);
  for (auto& p : same) {
    p.mean = Eigen::Vector3d(100, 200, 16000);
    p.n = 100;
  }
  auto s = solve(same, {});
  ASSERT_FALSE(s.has_value());
  EXPECT_EQ(s.error().code, ErrorCode::kInsufficientData);
}

TEST(BadInputs, AxisPeggedAtSaturationIsRejectedOrRefused) {
  // z clips at +0.5 g: every pose with z up has its z axis pegged at full scale.
  auto rec = solver_test::make_recording(random_device_truth(), solver_sim::pose_plan(26), kStandardGravityMps2, 0.003,
                                         100, 3, 1, 4);
  for (auto& u : rec.accel) u(2) = std::min(u(2), 0.5);
  SolveOptions opt;
  StaticDetectorOptions det;
  det.range_units = 0.5;
  auto rep = detect_static(rec, det);
  ASSERT_TRUE(rep.has_value());
  EXPECT_GT(rep->saturated_intervals, 0);
  auto r = solve_recording(rec, opt, det);
  if (r.has_value()) {
    EXPECT_FALSE(r->accepted);
    EXPECT_FALSE(r->reasons.empty());
  }
  // Without the range, the pegged axis is still recognised (frozen at the recording's extreme).
  auto r2 = solve_recording(rec, opt);
  if (r2.has_value()) {
    EXPECT_FALSE(r2->accepted);
  }
  // And when the solver is told the range, a saturated pose mean is a reason.
  std::mt19937_64 rng(5);
  auto poses = solver_sim::simulate(random_device_truth(), solver_sim::pose_plan(26), kStandardGravityMps2, 0.003, 200,
                                    rng, false);
  opt.range_units = 1.0;
  auto r3 = solve(poses, opt);
  ASSERT_TRUE(r3.has_value());
  EXPECT_FALSE(r3->accepted);
  EXPECT_EQ(r3->reasons.front().code, "pose_saturated");
}

TEST(BadInputs, RecordingThatNeverStandsStillIsAnError) {
  // Continuous tumbling: gravity direction sweeps around, never still.
  Recording rec;
  const auto t = random_device_truth();
  std::mt19937_64 rng(6);
  std::normal_distribution<double> nd(0.0, 0.003);
  for (int i = 0; i < 20000; ++i) {
    const double s = 0.01 * i;
    const Eigen::Vector3d d(std::cos(0.7 * s) * std::sin(0.3 * s + 1), std::sin(0.7 * s) * std::sin(0.3 * s + 1),
                            std::cos(0.3 * s + 1));
    rec.t_s.push_back(s);
    rec.accel.push_back(t.k.inverse() * (kStandardGravityMps2 * d) + t.b + Eigen::Vector3d(nd(rng), nd(rng), nd(rng)));
  }
  auto r = solve_recording(rec, {});
  ASSERT_FALSE(r.has_value());
  EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData);
  EXPECT_NE(r.error().message.find("never stands still"), std::string::npos) << r.error().message;
}

TEST(BadInputs, BadlySpreadPosesAreRefusedBeforeAnyFit) {
  // All 12 poses within 20° of +z: the flatness check refuses them before any fit (the closed-form
  // start would fail or give a meaningless start), naming the problem and the fix.
  std::vector<Eigen::Vector3d> dirs;
  for (int i = 0; i < 12; ++i) {
    const double a = 2.0 * M_PI * i / 12.0, tilt = (i % 2 ? 20.0 : 10.0) * M_PI / 180.0;
    dirs.emplace_back(std::sin(tilt) * std::cos(a), std::sin(tilt) * std::sin(a), std::cos(tilt));
  }
  std::mt19937_64 rng(7);
  const auto poses = solver_sim::simulate(random_device_truth(), dirs, kStandardGravityMps2, 0.003, 200, rng, false);
  for (Method m : {Method::kAutocal, Method::kMle, Method::kEllipsoid}) {
    SolveOptions opt;
    opt.method = m;
    auto r = solve(poses, opt);
    ASSERT_FALSE(r.has_value()) << method_name(m);
    EXPECT_EQ(r.error().code, ErrorCode::kInsufficientData) << r.error().message;
    EXPECT_NE(r.error().message.find("badly spread"), std::string::npos) << r.error().message;
    EXPECT_NE(r.error().message.find("add poses around all axes"), std::string::npos) << r.error().message;
  }
}

TEST(BadInputs, WellSpreadPosesPassTheFlatnessCheck) {
  // The same sensor over the 12-pose plan, and over a half sphere (no pose below the horizon, as
  // for a part that cannot be placed upside down): both solve.
  std::mt19937_64 rng(7);
  auto poses = solver_sim::simulate(random_device_truth(), solver_sim::pose_plan(12), kStandardGravityMps2, 0.003, 200,
                                    rng, false);
  EXPECT_TRUE(solve(poses, {}).has_value());
  std::vector<Eigen::Vector3d> upper;
  for (const auto& d : solver_sim::pose_plan(26))
    if (d.z() > -0.1) upper.push_back(d);
  poses = solver_sim::simulate(random_device_truth(), upper, kStandardGravityMps2, 0.003, 200, rng, false);
  auto r = solve(poses, {});
  EXPECT_TRUE(r.has_value()) << r.error().message;
}

TEST(BadInputs, NonPositiveCountAndBadGravityAreErrors) {
  std::mt19937_64 rng(8);
  auto poses = solver_sim::simulate(random_device_truth(), solver_sim::pose_plan(12), kStandardGravityMps2, 0.003, 200,
                                    rng, false);
  SolveOptions opt;
  opt.g_mps2 = std::nan("");
  EXPECT_EQ(solve(poses, opt).error().code, ErrorCode::kInvalidArgument);
  opt.g_mps2 = kStandardGravityMps2;
  poses[2].n = 0;
  EXPECT_EQ(solve(poses, opt).error().code, ErrorCode::kInvalidArgument);
}

TEST(BadInputs, ExactlyDeterminedFitIsNotAccepted) {
  std::mt19937_64 rng(9);
  auto poses = solver_sim::simulate(random_device_truth(), solver_sim::pose_plan(9), kStandardGravityMps2, 0.003, 200,
                                    rng, false);
  auto r = solve(poses, {});
  ASSERT_TRUE(r.has_value()) << r.error().message;
  EXPECT_FALSE(r->accepted);
  bool found = false;
  for (const auto& x : r->reasons) found = found || x.code == "no_redundancy";
  EXPECT_TRUE(found);
}

}  // namespace
}  // namespace calib::solver
