// SPDX-License-Identifier: MIT
// Static-interval detection on synthetic recordings: finds every still pose with correct
// statistics, adapts to the noise level, splits at sample gaps and honours min duration.
#include <gtest/gtest.h>

#include <functional>

#include "calib/solver/gravity.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "synthetic_recording.hpp"

namespace calib::solver {
namespace {

solver_sim::Truth detector_truth() {
  std::mt19937_64 rng(3);
  solver_sim::TruthSpread s;
  s.units_per_g = 16384;
  return solver_sim::random_truth(rng, s, kStandardGravityMps2);
}

TEST(StaticDetector, FindsEveryPoseAtAnyNoiseLevel) {
  const auto dirs = solver_sim::pose_plan(18);
  for (double noise : {2.0, 20.0, 200.0}) {  // counts per sample
    const auto rec = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, noise, 100, 4.0, 1.5, 5);
    auto rep = detect_static(rec, {});
    ASSERT_TRUE(rep.has_value()) << rep.error().message;
    ASSERT_EQ(rep->poses.size(), dirs.size()) << "noise " << noise;
    EXPECT_NEAR(rep->noise_variance, 3 * noise * noise, 0.3 * 3 * noise * noise);
    const Eigen::Matrix3d m = detector_truth().k.inverse();
    for (std::size_t i = 0; i < dirs.size(); ++i) {
      const auto& p = rep->poses[i];
      const Eigen::Vector3d expected = m * (kStandardGravityMps2 * dirs[i]) + detector_truth().b;
      EXPECT_LT((p.mean - expected).norm(), 6.0 * noise / std::sqrt(p.n)) << i;
      EXPECT_NEAR(p.cov.trace(), 3 * noise * noise, 0.4 * 3 * noise * noise);
      EXPECT_GE(p.t_end_s - p.t_start_s, 1.0);
      EXPECT_LT(p.t_end_s - p.t_start_s, 4.3);  // may reach into the slow start of the turn
    }
  }
}

TEST(StaticDetector, MinimumDurationDropsShortPoses) {
  const auto rec = solver_test::make_recording(detector_truth(), solver_sim::pose_plan(6), kStandardGravityMps2, 5.0,
                                               100, 1.6, 1.0, 6);
  StaticDetectorOptions opt;
  opt.min_still_s = 0.5;
  EXPECT_EQ(detect_static(rec, opt)->poses.size(), 6u);
  opt.min_still_s = 2.0;
  EXPECT_EQ(detect_static(rec, opt)->poses.size(), 0u);
  EXPECT_FALSE(detect_static_intervals(rec, opt).has_value());
}

TEST(StaticDetector, NoIntervalSpansASampleGap) {
  auto rec = solver_test::make_recording(detector_truth(), solver_sim::pose_plan(6), kStandardGravityMps2, 5.0, 100,
                                         8.0, 1.0, 7);
  // Remove 1 s in the middle of the first pose: a gap.
  for (std::size_t i = 400; i < rec.t_s.size(); ++i) rec.t_s[i] += 1.0;
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->gaps, 1);
  EXPECT_EQ(rep->poses.size(), 7u);
  EXPECT_LT(rep->poses[0].t_end_s, 4.0);
  EXPECT_GT(rep->poses[1].t_start_s, 5.0);
}

TEST(StaticDetector, RejectsTimeGoingBackwardsButKeepsEqualStamps) {
  auto rec = solver_test::make_recording(detector_truth(), solver_sim::pose_plan(6), kStandardGravityMps2, 5.0, 100,
                                         3.0, 1.0, 8);
  rec.t_s[50] = rec.t_s[49];  // host stamps: two rows received together
  EXPECT_TRUE(detect_static(rec, {}).has_value());
  rec.t_s[50] = rec.t_s[49] - 0.001;
  auto bad = detect_static(rec, {});
  ASSERT_FALSE(bad.has_value());
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(bad.error().message.find("sample 50"), std::string::npos);
}

TEST(StaticDetector, AveragesTemperature) {
  auto rec = solver_test::make_recording(detector_truth(), solver_sim::pose_plan(6), kStandardGravityMps2, 5.0, 100,
                                         3.0, 1.0, 9);
  for (std::size_t i = 0; i < rec.t_s.size(); ++i) rec.temp_c.push_back(20.0 + rec.t_s[i]);
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value());
  for (const auto& p : rep->poses) EXPECT_NEAR(p.temp_c, 20.0 + 0.5 * (p.t_start_s + p.t_end_s), 0.05);
}

TEST(StaticDetector, EndToEndCalibratesASimulatedRecording) {
  const auto t = detector_truth();
  const auto rec =
      solver_test::make_recording(t, solver_sim::pose_plan(18), kStandardGravityMps2, 20.0, 100, 4.0, 1.5, 10);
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

namespace calib::solver {
namespace {

// Every still pose found once, with a mean within 6σ of the truth.
void expect_poses(const DetectionReport& rep, const std::vector<Eigen::Vector3d>& dirs, double noise) {
  ASSERT_EQ(rep.poses.size(), dirs.size());
  const solver_sim::Truth t = detector_truth();
  const Eigen::Matrix3d m = t.k.inverse();
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    const Eigen::Vector3d expected = m * (kStandardGravityMps2 * dirs[i]) + t.b;
    EXPECT_LT((rep.poses[i].mean - expected).norm(), 6.0 * noise / std::sqrt(rep.poses[i].n)) << i;
  }
}

TEST(StaticDetectorLoggers, RowsRepeatedFourTimes) {
  // A logger writing at 400 rows/s from a sensor updating at 100 Hz: every update appears 4×.
  const auto dirs = solver_sim::pose_plan(12);
  const auto src = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, 20.0, 100, 4.0, 1.5, 21);
  Recording rec;
  for (std::size_t i = 0; i < src.accel.size(); ++i)
    for (int k = 0; k < 4; ++k) {
      rec.t_s.push_back(src.t_s[i] + 0.0025 * k);
      rec.accel.push_back(src.accel[i]);
    }
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  EXPECT_NEAR(rep->repeat_factor, 4.0, 0.01);
  EXPECT_NEAR(rep->update_rate_hz, 100.0, 1.0);
  EXPECT_NEAR(rep->noise_variance, 3 * 20.0 * 20.0, 0.3 * 3 * 20.0 * 20.0);  // from distinct updates
  expect_poses(*rep, dirs, 20.0);
  for (const auto& p : rep->poses) EXPECT_LE(p.n, 400);  // distinct samples, not rows
  StaticDetectorOptions keep;
  keep.collapse_repeats = false;
  auto raw = detect_static(rec, keep);
  ASSERT_TRUE(raw.has_value());
  EXPECT_LT(raw->noise_variance, 0.5 * rep->noise_variance);  // what collapsing repairs
}

// Every update of `src` written `runs(k)` times (k = update index) at 1 ms steps.
template <class Runs>
Recording repeated_rows(const Recording& src, Runs runs) {
  Recording rec;
  for (std::size_t i = 0; i < src.accel.size(); ++i) {
    const int times = runs(i);
    for (int k = 0; k < times; ++k) {
      rec.t_s.push_back(src.t_s[i] + 0.001 * k);
      rec.accel.push_back(src.accel[i]);
    }
  }
  return rec;
}

TEST(StaticDetectorLoggers, RowsRepeatedTwiceThriceAndIrregularly) {
  // Loggers at 2×, 3×, 2.5× (runs of 2 and 3) and with a jittery poll (runs of 1–4 at random,
  // 2.5× on average) the 100 Hz sensor's rate. At 2× exactly half the rows repeat.
  const auto dirs = solver_sim::pose_plan(12);
  const auto src = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, 20.0, 100, 4.0, 1.5, 25);
  std::mt19937_64 rng(7);
  std::uniform_int_distribution<int> jitter(1, 4);
  struct Pattern {
    const char* name;
    std::function<int(std::size_t)> runs;
    double factor;
  };
  const Pattern patterns[] = {
      {"2x", [](std::size_t) { return 2; }, 2.0},
      {"3x", [](std::size_t) { return 3; }, 3.0},
      {"2.5x", [](std::size_t i) { return i % 2 == 0 ? 2 : 3; }, 2.5},
      {"jitter 1-4", [&](std::size_t) { return jitter(rng); }, 2.5},
  };
  for (const Pattern& p : patterns) {
    const Recording rec = repeated_rows(src, p.runs);
    auto rep = detect_static(rec, {});
    ASSERT_TRUE(rep.has_value()) << p.name << ": " << rep.error().message;
    EXPECT_NEAR(rep->repeat_factor, p.factor, 0.05 * p.factor) << p.name;
    EXPECT_EQ(rep->distinct, src.accel.size()) << p.name;
    EXPECT_NEAR(rep->noise_variance, 3 * 20.0 * 20.0, 0.3 * 3 * 20.0 * 20.0) << p.name;
    expect_poses(*rep, dirs, 20.0);
    for (const auto& w : rep->poses) EXPECT_LE(w.n, 400) << p.name;  // distinct samples, not rows
  }
}

TEST(StaticDetectorLoggers, AQuietSensorsOwnRepeatsAreKept) {
  // A sensor quieter than its quantum (0.4 counts of noise, readings rounded): rows repeat on
  // their own, at random (most runs have length 1). Those are samples, not a logger's copies.
  const auto dirs = solver_sim::pose_plan(12);
  auto rec = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, 0.4, 100, 4.0, 1.5, 26);
  for (auto& u : rec.accel) u = u.array().round().matrix();
  std::size_t repeats = 0;
  for (std::size_t i = 1; i < rec.accel.size(); ++i) repeats += rec.accel[i] == rec.accel[i - 1] ? 1 : 0;
  const double fraction = static_cast<double>(repeats) / static_cast<double>(rec.accel.size());
  ASSERT_GT(fraction, 0.05);  // the case is real: many rows repeat
  ASSERT_LT(fraction, 0.5);
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  EXPECT_DOUBLE_EQ(rep->repeat_factor, 1.0);
  EXPECT_EQ(rep->distinct, rec.accel.size());
}

TEST(StaticDetectorLoggers, BurstyHostTimestamps) {
  // Host receive stamps: samples arrive in bursts of 1–4 stamped 0.2 ms apart, spacing 0.2 to
  // ~40 ms (median ≈ 0.2 ms), mean 10 ms.
  const auto dirs = solver_sim::pose_plan(12);
  auto rec = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, 20.0, 100, 4.0, 1.5, 22);
  std::mt19937_64 rng(5);
  std::uniform_int_distribution<int> burst(1, 4);
  for (std::size_t i = 0; i < rec.t_s.size();) {
    const std::size_t e = std::min(rec.t_s.size(), i + static_cast<std::size_t>(burst(rng)));
    for (std::size_t k = i; k < e; ++k) rec.t_s[k] = rec.t_s[e - 1] + 0.0002 * static_cast<double>(k - i);
    i = e;
  }
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  EXPECT_EQ(rep->gaps, 0);
  EXPECT_NEAR(rep->mean_dt_s, 0.01, 0.002);
  expect_poses(*rep, dirs, 20.0);
}

TEST(StaticDetectorLoggers, TapsAtPoseStartAndEnd) {
  // The operator's hand taps the sensor 0.3 s after it comes to rest and 0.3 s before it moves.
  const auto dirs = solver_sim::pose_plan(12);
  auto rec = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, 20.0, 100, 5.0, 1.5, 23);
  const std::size_t pose_len = 500, move_len = 150;
  for (std::size_t p = 0; p < dirs.size(); ++p) {
    const std::size_t start = p * (pose_len + move_len);
    for (std::size_t at : {start + 30, start + pose_len - 30})
      for (std::size_t k = 0; k < 3 && at + k < rec.accel.size(); ++k)
        rec.accel[at + k] += Eigen::Vector3d(4000, -3000, 6000);
  }
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value()) << rep.error().message;
  expect_poses(*rep, dirs, 20.0);
}

TEST(StaticDetectorLoggers, SlowTiltIsSplit) {
  // One pose tilts by 5° over its 6 s: the interval is split so that no piece averages the arc.
  const auto dirs = solver_sim::pose_plan(6);
  auto rec = solver_test::make_recording(detector_truth(), dirs, kStandardGravityMps2, 20.0, 100, 6.0, 1.5, 24);
  const Eigen::Matrix3d m = detector_truth().k.inverse();
  for (std::size_t k = 0; k < 600; ++k) {
    const double angle = 5.0 * M_PI / 180.0 * static_cast<double>(k) / 600.0;
    const Eigen::Vector3d tilted = Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitY()) * dirs[0];
    rec.accel[k] += m * (kStandardGravityMps2 * (tilted - dirs[0]));
  }
  auto rep = detect_static(rec, {});
  ASSERT_TRUE(rep.has_value());
  EXPECT_EQ(rep->tilted_intervals, 1);
  EXPECT_GT(rep->poses.size(), dirs.size());
}

}  // namespace
}  // namespace calib::solver
