// SPDX-License-Identifier: MIT
// Unit tests of the mock's truth model, noise and sensor output stage: bounds of a seeded
// truth, inversion of the canonical model, JSON round trip, noise σ against the density at
// the rate, quantisation and saturation, and determinism for a seed.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "noise.hpp"
#include "sensor.hpp"
#include "truth_model.hpp"

namespace calib::mock {
namespace {

Eigen::Vector3d forward(const TruthParams& t, const Eigen::Vector3d& u, double temp_c) {
  const double dt = temp_c - t.ref_temp_c;
  Eigen::Vector3d ut = u - t.bias - (t.bias_tc ? Eigen::Vector3d(*t.bias_tc * dt) : Eigen::Vector3d::Zero());
  if (t.quadratic) ut += t.quadratic->cwiseProduct(ut.cwiseProduct(ut));
  if (t.scale_tc) ut = ut.cwiseProduct(Eigen::Vector3d::Ones() + *t.scale_tc * dt);
  return t.matrix * ut;
}

TEST(TruthModel, SeededTruthStaysWithinTheIssueBounds) {
  TruthOptions o;
  for (std::uint64_t seed = 1; seed <= 200; ++seed) {
    const TruthParams t = generate_truth(seed, o, "S");
    for (int i = 0; i < 3; ++i) {
      // K = T·S with unit-diagonal T: the diagonal is the per-axis scale.
      const double nominal = kStandardGravity / 2048.0;
      const double scale_error = nominal / t.matrix(i, i) - 1.0;
      EXPECT_LE(std::abs(scale_error), 0.05 + 1e-12);
      EXPECT_LE(std::abs(t.bias[i]), 0.080 * 2048.0);
    }
    EXPECT_EQ(t.matrix(0, 1), 0.0);
    EXPECT_EQ(t.matrix(0, 2), 0.0);
    EXPECT_EQ(t.matrix(1, 2), 0.0);
    const double max_mis = 1.0 * std::numbers::pi / 180.0;
    EXPECT_LE(std::abs(t.matrix(1, 0) / t.matrix(0, 0)), max_mis + 1e-12);
    EXPECT_LE(std::abs(t.matrix(2, 1) / t.matrix(1, 1)), max_mis + 1e-12);
    EXPECT_FALSE(t.quadratic);
    EXPECT_FALSE(t.rotation);
  }
}

TEST(TruthModel, SameSeedSameTruthDifferentSeedDifferentTruth) {
  TruthOptions o;
  o.quadratic = true;
  o.temperature = true;
  o.housing_rotation_deg = 2.0;
  const TruthParams a = generate_truth(7, o, "A");
  const TruthParams b = generate_truth(7, o, "A");
  const TruthParams c = generate_truth(8, o, "A");
  EXPECT_EQ(truth_to_json(a, true), truth_to_json(b, true));
  EXPECT_NE(truth_to_json(a, true), truth_to_json(c, true));
  ASSERT_TRUE(a.rotation);
  EXPECT_NEAR((a.rotation->transpose() * *a.rotation - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(Eigen::AngleAxisd(*a.rotation).angle() * 180.0 / std::numbers::pi, 2.0, 1e-9);
}

TEST(TruthModel, ExpectedCountsInvertTheCanonicalModel) {
  TruthOptions o;
  o.quadratic = true;
  o.temperature = true;
  o.housing_rotation_deg = 5.0;
  const TruthParams t = generate_truth(42, o, "X");
  for (const Eigen::Vector3d& a : {Eigen::Vector3d(0, 0, kStandardGravity), Eigen::Vector3d(-kStandardGravity, 0, 0),
                                   Eigen::Vector3d(3.0, -4.0, 7.5), Eigen::Vector3d(50, -60, 100)}) {
    for (double temp : {25.0, -10.0, 60.0}) {
      const Eigen::Vector3d u = expected_counts(t, a, temp);
      EXPECT_LT((forward(t, u, temp) - a).norm(), 1e-9) << a.transpose() << " at " << temp;
    }
  }
}

TEST(TruthModel, JsonRoundTripKeepsEveryTerm) {
  TruthOptions o;
  o.quadratic = true;
  o.temperature = true;
  o.housing_rotation_deg = 1.0;
  TruthParams t = generate_truth(3, o, "MOCK-3-0");
  t.noise_counts = Eigen::Vector3d(1, 2, 3);
  const nlohmann::json j = truth_to_json(t, false);
  for (const char* key : {"matrix", "bias", "noise_counts", "g", "serial", "quadratic", "bias_tc", "scale_tc",
                          "ref_temp_c", "rotation"}) {
    EXPECT_TRUE(j.contains(key)) << key;
  }
  auto back = truth_from_json(j);
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(truth_to_json(*back, false), j);
  nlohmann::json bad = j;
  bad["matrix"][1] = {1, 2};
  EXPECT_FALSE(truth_from_json(bad));
  EXPECT_FALSE(truth_from_json(nlohmann::json::array()));
}

TEST(Noise, SigmaFollowsTheDensityAtTheRate) {
  // 150 µg/√Hz at 100 Hz: 150e-6·√50 g = 1.0607 mg = 2.172 counts at 2048 counts/g.
  EXPECT_NEAR(noise_sigma_counts(150.0, 100.0, 2048.0), 2.17223, 1e-4);
  EXPECT_NEAR(noise_sigma_counts(150.0, 8000.0, 2048.0) / noise_sigma_counts(150.0, 100.0, 2048.0), std::sqrt(80.0),
              1e-12);
}

TEST(Noise, SampleStdOfTheSensorMatchesTheDensity) {
  for (double rate : {100.0, 1000.0, 8000.0}) {
    TruthParams t = generate_truth(5, TruthOptions{}, "N");
    const double sigma = noise_sigma_counts(150.0, rate, 2048.0);
    t.noise_counts = Eigen::Vector3d::Constant(sigma);
    Sensor sensor(t, SensorConfig{}, 99);
    const int n = 40000;
    Eigen::Vector3d sum = Eigen::Vector3d::Zero();
    Eigen::Vector3d sq = Eigen::Vector3d::Zero();
    for (int i = 0; i < n; ++i) {
      const RawReading r = sensor.read(Eigen::Vector3d(0, 0, kStandardGravity), Eigen::Vector3d::Zero(), 25.0);
      const Eigen::Vector3d v(r.accel[0], r.accel[1], r.accel[2]);
      sum += v;
      sq += v.cwiseProduct(v);
    }
    const Eigen::Vector3d mean = sum / n;
    // Quantisation adds the variance of a uniform ±0.5 count error, 1/12 count².
    const double expected = std::sqrt(sigma * sigma + 1.0 / 12.0);
    for (int i = 0; i < 3; ++i) {
      const double std = std::sqrt(sq[i] / n - mean[i] * mean[i]);
      EXPECT_NEAR(std / expected, 1.0, 0.03) << "rate " << rate << " axis " << i;
    }
    const Eigen::Vector3d u = expected_counts(t, Eigen::Vector3d(0, 0, kStandardGravity), 25.0);
    EXPECT_LT((mean - u).norm(), 5.0 * expected / std::sqrt(n) * 3.0);
  }
}

TEST(Sensor, QuantisesToNearestAndSaturatesAtTheRange) {
  EXPECT_EQ(quantise_saturate(10.4, 16, 2048), 10);
  EXPECT_EQ(quantise_saturate(10.6, 16, 2048), 11);
  EXPECT_EQ(quantise_saturate(-10.6, 16, 2048), -11);
  EXPECT_EQ(quantise_saturate(1e9, 16, 2048), 32767);
  EXPECT_EQ(quantise_saturate(-1e9, 16, 2048), -32768);
  EXPECT_EQ(quantise_saturate(std::nan(""), 16, 2048), 32767);
  EXPECT_EQ(quantise_saturate(5000, 2, 2048), 4095);

  TruthParams t = generate_truth(1, TruthOptions{}, "Q");
  Sensor sensor(t, SensorConfig{}, 1);
  const RawReading r = sensor.read(Eigen::Vector3d(0, 0, 40 * kStandardGravity), Eigen::Vector3d::Zero(), 25.0);
  EXPECT_EQ(r.accel[2], 32767);
  const RawReading s = sensor.read(Eigen::Vector3d(-40 * kStandardGravity, 0, 0), Eigen::Vector3d::Zero(), 25.0);
  EXPECT_EQ(s.accel[0], -32768);
  // Noise-free reading equals the rounded forward model.
  const Eigen::Vector3d a(1.0, -2.0, 9.0);
  const RawReading q = sensor.read(a, Eigen::Vector3d::Zero(), 25.0);
  const Eigen::Vector3d u = expected_counts(t, a, 25.0);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(q.accel[static_cast<std::size_t>(i)], std::lround(u[i]));
}

TEST(Sensor, SameSeedGivesAnIdenticalSampleStream) {
  TruthParams t = generate_truth(7, TruthOptions{}, "D");
  t.noise_counts = Eigen::Vector3d::Constant(20.0);
  Sensor a(t, SensorConfig{}, 1234);
  Sensor b(t, SensorConfig{}, 1234);
  Sensor c(t, SensorConfig{}, 1235);
  int differ = 0;
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d f(0.1 * i, 0, kStandardGravity);
    const RawReading ra = a.read(f, Eigen::Vector3d::Zero(), 25.0);
    const RawReading rb = b.read(f, Eigen::Vector3d::Zero(), 25.0);
    const RawReading rc = c.read(f, Eigen::Vector3d::Zero(), 25.0);
    ASSERT_EQ(ra.accel, rb.accel) << "at " << i;
    differ += ra.accel != rc.accel ? 1 : 0;
  }
  EXPECT_GT(differ, 900);
}

}  // namespace
}  // namespace calib::mock
