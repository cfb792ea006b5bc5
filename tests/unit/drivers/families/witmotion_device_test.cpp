// SPDX-License-Identifier: MIT
// The WitMotion device on its simulator (mock_device --family witmotion) over a real pty:
// found by the probe chain with no family named, identity and capabilities from its
// registers, N samples with 0 gaps de-calibrated to the truth's raw counts, and
// read_calibration equal to the simulator's factory offset registers (--truth-out).
#include <gtest/gtest.h>

#include <cstdio>

#include "device_sim_util.hpp"
#include "mock_harness.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"

namespace calib::drivers {
namespace {

using namespace std::chrono_literals;

TEST(WitMotionDevice, ProbedStreamsRawCountsAndReadsOffsets) {
  test::FamilyProcess sim("witmotion", {"--witmotion-offset-lsb-counts", "2.048", "--noise-ug-rthz", "50"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = mock::test::read_json(sim.path("truth.json"));
  auto dev = test::open_unnamed(sim.path("pty"), "serial=WT-BENCH-1&offset_lsb_counts=2.048");
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  EXPECT_EQ(d.identity().family, "witmotion");
  EXPECT_EQ(d.identity().serial, "WT-BENCH-1");
  EXPECT_FALSE(d.identity().firmware.empty());
  EXPECT_EQ(d.capabilities().counts_per_g, 2048.0);
  // Raised from the power-on 10 Hz: 9600 baud carries 3 packet types × 11 bytes up to 26 Hz.
  EXPECT_EQ(d.capabilities().rate_hz, 20U);

  auto st = d.read_calibration();
  ASSERT_TRUE(st) << st.error().message;
  for (std::size_t i = 0; i < 3; ++i) {
    const double reg = truth["family"]["factory_offsets"][i].get<double>();
    EXPECT_DOUBLE_EQ(st->value.bias[i], reg * 2.048) << i;
  }
  const StoragePlan plan = d.plan_storage(st->value);
  EXPECT_FALSE(plan.complete);
  EXPECT_NE(plan.host_side.find("scale and misalignment"), std::string::npos);

  constexpr std::size_t kN = 15;
  const auto got = test::collect(d, kN, 4s);
  ASSERT_GE(got.size(), kN);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_EQ(got[i].seq, got[i - 1].seq + 1);
  EXPECT_EQ(d.stats().sequence_gaps, 0U);
  EXPECT_EQ(d.stats().frames_rejected, 0U);
  const Eigen::Vector3d want = test::expected_counts(truth, Eigen::Vector3d(0, 0, 1));
  double worst = 0.0;
  for (std::size_t a = 0; a < 3; ++a) {
    double m = 0.0;
    for (const auto& s : got) m += s.accel[a] / static_cast<double>(got.size());
    worst = std::max(worst, std::abs(m - want[static_cast<Eigen::Index>(a)]));
  }
  EXPECT_LT(worst, 4.0);  // int16 output + offset·unit rounding, plus noise
  std::printf(
      "[ figures  ] witmotion device: %zu samples, 0 gaps, de-calibrated mean vs truth raw: worst %.2f counts\n",
      got.size(), worst);
}

}  // namespace
}  // namespace calib::drivers

namespace calib::drivers {
namespace {

// write_calibration with the register unit unknown: measured on the device, the truth's bias
// written as offset registers (unlock + save), read back, persisted in the simulator's flash,
// and the output afterwards bias-free.
TEST(WitMotionDevice, WriteMeasuresTheUnitAndStoresTheOffsets) {
  test::FamilyProcess sim("witmotion", {"--witmotion-offset-lsb-counts", "2.048", "--noise-ug-rthz", "50"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = mock::test::read_json(sim.path("truth.json"));
  auto dev = test::open_unnamed(sim.path("pty"), "serial=WT-BENCH-2");
  ASSERT_TRUE(dev) << dev.error().message;
  Calibration want;
  for (std::size_t i = 0; i < 3; ++i) want.bias[i] = truth["bias"][i].get<double>();
  const auto st = (*dev)->write_calibration((*dev)->plan_storage(want).on_device, 1);
  ASSERT_TRUE(st) << st.error().message;
  const auto flash = mock::test::read_json(sim.path("flash.json"));
  const char* keys[3] = {"05", "06", "07"};
  for (std::size_t i = 0; i < 3; ++i) {
    const double exact = truth["bias"][i].get<double>() / 2.048;
    const auto reg = static_cast<std::int16_t>(flash["registers"][keys[i]].get<std::uint16_t>());
    EXPECT_NEAR(reg, exact, 0.02 * std::abs(exact) + 1.0) << i;  // within the measured unit's error
    EXPECT_NEAR(st->value.bias[i], want.bias[i], 0.02 * std::abs(want.bias[i]) + 3.0) << i;
  }
  const auto got = test::collect(**dev, 10, 3s);
  ASSERT_GE(got.size(), 10U);
  const double unit = st->value.bias[0] / static_cast<std::int16_t>(flash["registers"]["05"].get<std::uint16_t>());
  // The device's own output (sample − register·unit) is the truth's raw value minus its bias.
  const Eigen::Vector3d raw = test::expected_counts(truth, Eigen::Vector3d(0, 0, 1));
  double worst = 0.0;
  for (std::size_t a = 0; a < 3; ++a) {
    const auto reg = static_cast<std::int16_t>(flash["registers"][keys[a]].get<std::uint16_t>());
    double m = 0.0;
    for (const auto& s : got) m += (s.accel[a] - reg * unit) / static_cast<double>(got.size());
    worst = std::max(worst, std::abs(m - (raw[static_cast<Eigen::Index>(a)] - want.bias[a])));
  }
  EXPECT_LT(worst, 6.0);
  std::printf("[ figures  ] witmotion output after write-back: worst axis %.2f counts from bias-free\n", worst);
  std::printf("[ figures  ] witmotion write-back: unit measured %.4f counts/LSB (truth 2.048), registers %s %s %s\n",
              unit, flash["registers"]["05"].dump().c_str(), flash["registers"]["06"].dump().c_str(),
              flash["registers"]["07"].dump().c_str());
}

}  // namespace
}  // namespace calib::drivers
