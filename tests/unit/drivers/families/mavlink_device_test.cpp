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

INSTANTIATE_TEST_SUITE_P(
    Boards, MavlinkDevice,
    ::testing::Values(Board{"mavlink-ardupilot", 0, "ArduPilot", {"INS_ACCOFFS_X", "INS_ACCSCAL_X"}},
                      Board{"mavlink-px4", 1, "PX4", {"CAL_ACC1_XOFF", "CAL_ACC1_XSCALE"}}));

}  // namespace
}  // namespace calib::drivers

namespace calib::drivers {
namespace {

// write_calibration: the m6 part goes to the board as PARAM_SETs confirmed by their echo
// (PX4 then PREFLIGHT_STORAGE), the read back equals it, and the simulator stored it; a
// board that refuses calibration writes fails at "stage:" and keeps its old parameters.
class MavlinkWrite : public ::testing::TestWithParam<Board> {};

TEST_P(MavlinkWrite, ParamSetEchoedStoredAndRefusalKeepsOldValues) {
  const Board b = GetParam();
  for (const bool refuse : {false, true}) {
    std::vector<std::string> extra{"--imus", "2"};
    if (refuse) extra.push_back("--nak-writes");
    test::FamilyProcess sim(b.family, extra);
    ASSERT_TRUE(sim.proc->wait_ready(5s));
    auto dev = test::open_unnamed(sim.path("pty"), "imu=" + std::to_string(b.imu));
    ASSERT_TRUE(dev) << dev.error().message;
    auto before = (*dev)->read_calibration();
    ASSERT_TRUE(before);
    Calibration want = before->value;
    want.model = "m9";
    want.matrix[1] = 1e-9;  // misalignment: stays host-side
    for (std::size_t i = 0; i < 3; ++i) {
      want.matrix[4 * i] *= 1.0 + 0.001 * static_cast<double>(i + 1);
      want.bias[i] += 1000.0 * static_cast<double>(i + 1);
    }
    const StoragePlan plan = (*dev)->plan_storage(want);
    EXPECT_NE(plan.host_side.find("misalignment"), std::string::npos);
    auto st = (*dev)->write_calibration(plan.on_device, 1);
    if (refuse) {
      ASSERT_FALSE(st);
      EXPECT_EQ(st.error().message.rfind("stage: ", 0), 0U) << st.error().message;
      auto after = (*dev)->read_calibration();
      ASSERT_TRUE(after);
      EXPECT_EQ(after->value, before->value);
      continue;
    }
    ASSERT_TRUE(st) << st.error().message;
    for (std::size_t i = 0; i < 3; ++i) {
      EXPECT_NEAR(st->value.matrix[4 * i], plan.on_device.matrix[4 * i], 1e-7 * plan.on_device.matrix[4 * i]) << i;
      EXPECT_NEAR(st->value.bias[i], plan.on_device.bias[i], 1e-6 * std::abs(plan.on_device.bias[i]) + 0.01) << i;
    }
    EXPECT_EQ(st->value.matrix[1], 0.0);
    // Stored on the board (ArduPilot at each PARAM_SET, PX4 by PREFLIGHT_STORAGE).
    const auto flash = mock::test::read_json(sim.path("flash.json"));
    const double cpg = (*dev)->capabilities().counts_per_g;
    EXPECT_NEAR(flash["params"][b.params[0]].get<double>(), plan.on_device.bias[0] * 9.80665 / cpg, 1e-5);
    EXPECT_NEAR(flash["params"][b.params[1]].get<double>(), plan.on_device.matrix[0] * cpg / 9.80665, 1e-6);
  }
}

INSTANTIATE_TEST_SUITE_P(
    Boards, MavlinkWrite,
    ::testing::Values(Board{"mavlink-ardupilot", 0, "ArduPilot", {"INS_ACCOFFS_X", "INS_ACCSCAL_X"}},
                      Board{"mavlink-px4", 1, "PX4", {"CAL_ACC1_XOFF", "CAL_ACC1_XSCALE"}}));

}  // namespace
}  // namespace calib::drivers
