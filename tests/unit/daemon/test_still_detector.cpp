// SPDX-License-Identifier: MIT
// Still detector: learns the noise, flags motion, merges block statistics exactly.
#include <gtest/gtest.h>

#include <random>

#include "calib/signal/still_detector.hpp"

using namespace calib::signal;
using calib::drivers::Sample;

namespace {
Sample make(double x, double y, double z, std::uint32_t seq) {
  Sample s;
  s.seq = seq;
  s.t_us = seq * 10000ULL;
  s.accel = {static_cast<std::int32_t>(std::lround(x)), static_cast<std::int32_t>(std::lround(y)),
             static_cast<std::int32_t>(std::lround(z))};
  return s;
}
StillDetectorConfig config() {
  StillDetectorConfig c;
  c.block_s = 0.1;
  c.k_sigma = 3.0;
  c.floor_units = 1.0;
  c.ceiling_units = 0.05 / 9.80665 * 16384;  // ≈ 83.5 counts
  return c;
}
}  // namespace

TEST(BlockStats, MergeEqualsOnePass) {
  std::mt19937 rng(3);
  std::normal_distribution<double> n(0, 5);
  BlockStats all;
  BlockStats a;
  BlockStats b;
  for (std::uint32_t i = 0; i < 200; ++i) {
    const Sample s = make(1000 + n(rng), -200 + n(rng), 16000 + n(rng), i);
    all.add(s);
    (i < 77 ? a : b).add(s);
  }
  a.merge(b);
  EXPECT_EQ(a.n, all.n);
  EXPECT_LT((a.mean() - all.mean()).norm(), 1e-9);
  EXPECT_LT((a.cov() - all.cov()).norm(), 1e-6);
  EXPECT_EQ(a.t_first_us, all.t_first_us);
  EXPECT_EQ(a.t_last_us, all.t_last_us);
}

TEST(StillDetector, LearnsNoiseAndCallsStill) {
  StillDetector d(config(), 100.0);
  EXPECT_EQ(d.block_samples(), 10);
  std::mt19937 rng(1);
  std::normal_distribution<double> n(0, 4.0);
  int still = 0;
  int blocks = 0;
  for (std::uint32_t i = 0; i < 3000; ++i) {
    if (auto v = d.push(make(n(rng), n(rng), 16384 + n(rng), i))) {
      ++blocks;
      still += v->still ? 1 : 0;
    }
  }
  EXPECT_EQ(blocks, 300);
  EXPECT_GE(still, 299);
  ASSERT_TRUE(d.noise_learned());
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(d.noise()[k], 4.0, 0.8);
}

TEST(StillDetector, MotionIsNotStill) {
  StillDetector d(config(), 100.0);
  std::mt19937 rng(2);
  std::normal_distribution<double> n(0, 4.0);
  std::uint32_t seq = 0;
  for (int i = 0; i < 500; ++i) d.push(make(n(rng), n(rng), 16384 + n(rng), seq++));
  // A 90° rotation over one second: about 160 counts per sample on two axes.
  int moving = 0;
  int blocks = 0;
  for (int i = 0; i < 100; ++i) {
    const double a = 1.5707963 * i / 100.0;
    if (auto v = d.push(make(16384 * std::sin(a) + n(rng), n(rng), 16384 * std::cos(a) + n(rng), seq++))) {
      ++blocks;
      moving += v->still ? 0 : 1;
      EXPECT_LT(v->stillness, 1.0);
    }
  }
  EXPECT_EQ(moving, blocks);
  // A slow drift that a 0.1 s block cannot see is caught by the session's drift test, not here;
  // a vibration three times the learned noise is.
  std::normal_distribution<double> shake(0, 20.0);
  int shaking = 0;
  for (int i = 0; i < 100; ++i) {
    if (auto v = d.push(make(shake(rng), shake(rng), 16384 + shake(rng), seq++))) shaking += v->still ? 0 : 1;
  }
  EXPECT_EQ(shaking, 10);
}

TEST(StillDetector, CeilingBoundsANoisySensor) {
  StillDetector d(config(), 100.0);
  std::mt19937 rng(4);
  std::normal_distribution<double> n(0, 200.0);  // σ above the 0.05 m/s² ceiling
  int still = 0;
  for (std::uint32_t i = 0; i < 1000; ++i) {
    if (auto v = d.push(make(n(rng), n(rng), 16384 + n(rng), i))) still += v->still ? 1 : 0;
  }
  EXPECT_EQ(still, 0);
  EXPECT_FALSE(d.noise_learned());
}
