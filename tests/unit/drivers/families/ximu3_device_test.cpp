// SPDX-License-Identifier: MIT
// The x-IMU3 device on its simulator (mock_device --family x-imu3) over a real pty: found by
// the probe chain with no family named, serial from the ping, N samples with 0 gaps whose
// de-calibrated mean matches the truth's raw values, and read_calibration equal to the
// simulator's factory settings (--truth-out "family"."factory_calibration").
#include <gtest/gtest.h>

#include <cstdio>

#include "device_sim_util.hpp"
#include "mock_harness.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"

namespace calib::drivers {
namespace {

using namespace std::chrono_literals;

TEST(XImu3Device, ProbedStreamsRawAndReadsFactorySettings) {
  test::FamilyProcess sim("x-imu3", {"--noise-ug-rthz", "50"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = mock::test::read_json(sim.path("truth.json"));
  auto dev = test::open_unnamed(sim.path("pty"));
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  EXPECT_EQ(d.identity().family, "x-imu3");
  EXPECT_EQ(d.identity().serial, truth["serial"].get<std::string>());
  EXPECT_EQ(d.capabilities().rate_hz, 50U);
  const double cpg = d.capabilities().counts_per_g;
  EXPECT_EQ(cpg, 1e6);

  auto st = d.read_calibration();
  ASSERT_TRUE(st) << st.error().message;
  const auto& f = truth["family"]["factory_calibration"];
  constexpr double kG = 9.80665;
  for (std::size_t r = 0; r < 3; ++r) {
    EXPECT_NEAR(st->value.bias[r], f["accelerometer_offset"][r].get<double>() * cpg, 1e-6) << r;
    for (std::size_t c = 0; c < 3; ++c) {
      const double k = kG * f["accelerometer_misalignment"][3 * r + c].get<double>() *
                       f["accelerometer_sensitivity"][c].get<double>() / cpg;
      EXPECT_NEAR(st->value.matrix[3 * r + c], k, 1e-15) << r << c;
    }
  }
  // Float settings: the rounding stays host-side, so the plan is never complete.
  const StoragePlan plan = d.plan_storage(st->value);
  EXPECT_FALSE(plan.complete);
  EXPECT_EQ(plan.host_side, "the float rounding of M, s and b");

  constexpr std::size_t kN = 100;
  const auto got = test::collect(d, kN, 5s);
  ASSERT_GE(got.size(), kN);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_EQ(got[i].seq, got[i - 1].seq + 1);
  EXPECT_EQ(d.stats().sequence_gaps, 0U);
  const double sim_cpg = truth["family"]["counts_per_raw_unit"].get<double>();
  const Eigen::Vector3d want_g = test::expected_counts(truth, Eigen::Vector3d(0, 0, 1)) / sim_cpg;
  double worst = 0.0;
  for (std::size_t a = 0; a < 3; ++a) {
    double m = 0.0;
    for (const auto& s : got) m += s.accel[a] / cpg / static_cast<double>(got.size());
    worst = std::max(worst, std::abs(m - want_g[static_cast<Eigen::Index>(a)]));
  }
  EXPECT_LT(worst, 0.001);
  std::printf("[ figures  ] x-imu3 device: %zu samples, 0 gaps, raw recovered vs truth: worst %.6f g\n", got.size(),
              worst);
}

}  // namespace
}  // namespace calib::drivers
