// SPDX-License-Identifier: MIT
// The MAVLink device on its simulators (mock_device --family mavlink-ardupilot|mavlink-px4)
// over a real pty: found by the probe chain (HEARTBEAT) with no family named, N samples of
// the chosen IMU instance with 0 gaps whose host-side de-corrected mean matches the truth's
// raw values, and read_calibration equal to the simulator's parameters (flash.json).
#include <gtest/gtest.h>

#include <cstdio>

#include "device_sim_util.hpp"
#include "mock_harness.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"

namespace calib::drivers {
namespace {

using namespace std::chrono_literals;

struct Board {
  const char* family;
  int imu;
  const char* vendor;
  std::array<const char*, 2> params;  // offset X and scale X of that instance
};

class MavlinkDevice : public ::testing::TestWithParam<Board> {};

TEST_P(MavlinkDevice, ProbedStreamsRawAndReadsParameters) {
  const Board b = GetParam();
  test::FamilyProcess sim(b.family, {"--imus", "2", "--noise-ug-rthz", "50"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth_all = mock::test::read_json(sim.path("truth.json"));
  auto dev = test::open_unnamed(sim.path("pty"), "imu=" + std::to_string(b.imu));
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  EXPECT_EQ(d.identity().family, "mavlink");
  EXPECT_EQ(d.identity().vendor, b.vendor);
  EXPECT_FALSE(d.identity().serial.empty());

  auto st = d.read_calibration();
  ASSERT_TRUE(st) << st.error().message;
  const auto& truth = truth_all[static_cast<std::size_t>(b.imu)];
  const auto& old = truth["family"]["old_calibration"];
  constexpr double kG = 9.80665;
  const double cpg = d.capabilities().counts_per_g;
  EXPECT_NEAR(st->value.bias[0], old[b.params[0]].get<double>() * cpg / kG, 1e-2);
  EXPECT_NEAR(st->value.matrix[0], old[b.params[1]].get<double>() * kG / cpg, 1e-12);
  EXPECT_FALSE(d.plan_storage(st->value).complete);

  constexpr std::size_t kN = 100;
  const auto got = test::collect(d, kN, 5s);
  ASSERT_GE(got.size(), kN);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_EQ(got[i].seq, got[i - 1].seq + 1);
  EXPECT_EQ(d.stats().sequence_gaps, 0U);
  const Eigen::Vector3d want_mps2 =
      test::expected_counts(truth, Eigen::Vector3d(0, 0, 1)) / truth["family"]["counts_per_raw_unit"].get<double>();
  double worst = 0.0;
  for (std::size_t a = 0; a < 3; ++a) {
    double m = 0.0;
    for (const auto& s : got) m += s.accel[a] / cpg * kG / static_cast<double>(got.size());
    worst = std::max(worst, std::abs(m - want_mps2[static_cast<Eigen::Index>(a)]));
  }
  EXPECT_LT(worst, 0.02);  // ArduPilot sends mG (int16)
  std::printf("[ figures  ] %s imu %d device: %zu samples, 0 gaps, raw recovered vs truth: worst %.5f m/s^2\n",
              b.family, b.imu, got.size(), worst);
}

INSTANTIATE_TEST_SUITE_P(Boards, MavlinkDevice,
                         ::testing::Values(Board{"mavlink-ardupilot", 0, "ArduPilot", {"INS_ACCOFFS_X", "INS_ACCSCAL_X"}},
                                           Board{"mavlink-px4", 1, "PX4", {"CAL_ACC1_XOFF", "CAL_ACC1_XSCALE"}}));

}  // namespace
}  // namespace calib::drivers
