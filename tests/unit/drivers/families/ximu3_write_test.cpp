// SPDX-License-Identifier: MIT
// The x-IMU3 device's requests on its simulator over a real pty: set_rate (divisor + apply,
// the stream at the new rate with consecutive sequence numbers), no write without the
// factory opt-in, and with it the factory-mode write (three keys, save, apply, read back)
// whose new settings become what the driver inverts, so the raw values it delivers do not
// move; a lost save echo and a disconnect during the write each leave the previous settings.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cstdio>
#include <thread>

#include "calib/drivers/units.hpp"
#include "device_sim_util.hpp"
#include "mock_harness.hpp"
#include "sim_process.hpp"

namespace calib::drivers {
namespace {

using namespace std::chrono_literals;

Eigen::Vector3d mean_accel(const std::vector<Sample>& got) {
  Eigen::Vector3d m = Eigen::Vector3d::Zero();
  for (const auto& s : got) m += Eigen::Vector3d(s.accel[0], s.accel[1], s.accel[2]);
  return m / static_cast<double>(std::max<std::size_t>(1, got.size()));
}

// The settings file (--flash) as the three keys.
std::vector<double> flash_offset(const mock::test::TempDir& dir) {
  const auto j = mock::test::read_json(dir / "flash.json");
  return j["accelerometer_offset"].get<std::vector<double>>();
}

// A calibration near the device's own: 1 % more scale on x, a small cross term, an offset moved by 0.01 g.
Calibration moved(const Calibration& c) {
  Calibration n = c;
  n.matrix[0] *= 1.01;
  n.matrix[3] += 1e-3 * c.matrix[4];
  for (std::size_t i = 0; i < 3; ++i) n.bias[i] += 1e4 * static_cast<double>(i + 1);  // 0.01·(i+1) g
  return n;
}

TEST(XImu3Write, SetRateStreamsAtTheRequestedRate) {
  test::FamilyProcess sim("x-imu3");
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  auto dev = test::open_unnamed(sim.path("pty"));
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  EXPECT_EQ(d.capabilities().rate_hz, 50U);
  const auto& rates = d.capabilities().rates_hz;
  EXPECT_NE(std::find(rates.begin(), rates.end(), 100U), rates.end());
  auto bad = d.set_rate(33);
  ASSERT_FALSE(bad);
  EXPECT_EQ(bad.error().code, ErrorCode::kInvalidArgument);
  ASSERT_TRUE(d.set_rate(100)) << "set_rate(100)";
  EXPECT_EQ(d.capabilities().rate_hz, 100U);
  const auto got = test::collect(d, 100, 5s);
  ASSERT_GE(got.size(), 100U);
  std::vector<std::uint64_t> dt;
  for (std::size_t i = 1; i < got.size(); ++i) {
    ASSERT_EQ(got[i].seq, got[i - 1].seq + 1) << i;
    dt.push_back(got[i].t_us - got[i - 1].t_us);
  }
  std::sort(dt.begin(), dt.end());
  EXPECT_EQ(dt[dt.size() / 2], 10000U);  // 400 Hz / 4
  EXPECT_EQ(d.stats().sequence_gaps, 0U);
  // Back down while streaming: the count goes on without a gap or a step back.
  SampleRing ring(4096);
  ASSERT_TRUE(d.start_stream(ring));
  std::this_thread::sleep_for(200ms);
  ASSERT_TRUE(d.set_rate(25));
  std::this_thread::sleep_for(400ms);
  (void)d.stop_stream();
  std::vector<Sample> both;
  Sample s;
  while (ring.try_pop(s)) both.push_back(s);
  ASSERT_GE(both.size(), 25U);
  for (std::size_t i = 1; i < both.size(); ++i) ASSERT_EQ(both[i].seq, both[i - 1].seq + 1) << i;
  EXPECT_EQ(both.back().t_us - both[both.size() - 2].t_us, 40000U);
  std::printf("[ figures  ] x-imu3 set_rate: 100 Hz median interval %llu us, %zu samples across 100 -> 25 Hz, 0 gaps\n",
              static_cast<unsigned long long>(dt[dt.size() / 2]), both.size());
}

TEST(XImu3Write, WithoutTheFactoryOptInNothingIsWritten) {
  test::FamilyProcess sim("x-imu3");
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  auto dev = test::open_unnamed(sim.path("pty"));
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  EXPECT_FALSE(d.capabilities().flash_calibration);
  EXPECT_FALSE(d.capabilities().calibrated_output);
  const auto warnings = d.warnings();
  ASSERT_EQ(warnings.size(), 1U);
  EXPECT_NE(warnings[0].find("factory=1"), std::string::npos) << warnings[0];
  auto st = d.read_calibration();
  ASSERT_TRUE(st);
  const auto before = flash_offset(sim.dir);
  auto w = d.write_calibration(moved(st->value), 1);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::kUnsupported);
  EXPECT_EQ(flash_offset(sim.dir), before);
}

TEST(XImu3Write, FactoryWriteBecomesWhatTheDriverInverts) {
  test::FamilyProcess sim("x-imu3", {"--noise-ug-rthz", "50"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  auto dev = test::open_unnamed(sim.path("pty"), "factory=1");
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  EXPECT_TRUE(d.capabilities().flash_calibration);
  EXPECT_TRUE(d.warnings().empty());
  const Eigen::Vector3d raw_before = mean_accel(test::collect(d, 100, 5s));
  auto st = d.read_calibration();
  ASSERT_TRUE(st) << st.error().message;
  const Calibration want = moved(st->value);
  auto w = d.write_calibration(want, 1);
  ASSERT_TRUE(w) << w.error().message;
  for (std::size_t i = 0; i < 9; ++i) EXPECT_NEAR(w->value.matrix[i], want.matrix[i], 2e-6 * 1e-5) << i;
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(w->value.bias[i], want.bias[i], 0.05) << i;  // counts (1e6/g)
  const auto saved = flash_offset(sim.dir);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR(saved[i], want.bias[i] / 1e6, 1e-8) << i;
  // The device now applies the new settings; inverted with them, the raw values stay put.
  const Eigen::Vector3d raw_after = mean_accel(test::collect(d, 100, 5s));
  EXPECT_LT((raw_after - raw_before).cwiseAbs().maxCoeff(), 300.0)
      << raw_before.transpose() << " / " << raw_after.transpose();  // 0.0003 g
  // Calibrated output is the device's own: K_new·(u − b_new) in µm/s².
  ASSERT_TRUE(d.set_output_mode(OutputMode::kCalibrated));
  const auto cal = test::collect(d, 50, 5s);
  ASSERT_GE(cal.size(), 50U);
  EXPECT_TRUE((cal.back().flags & kSampleCalibrated) != 0);
  Eigen::Matrix3d k;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) k(r, c) = want.matrix[static_cast<std::size_t>(3 * r + c)];
  const Eigen::Vector3d expect_um = 1e6 * k * (raw_after - Eigen::Vector3d(want.bias[0], want.bias[1], want.bias[2]));
  EXPECT_LT((mean_accel(cal) - expect_um).cwiseAbs().maxCoeff(), 5000.0);  // 0.005 m/s²
  std::printf("[ figures  ] x-imu3 factory write: raw mean moved %.1f counts (1e6/g) across the write\n",
              (raw_after - raw_before).cwiseAbs().maxCoeff());
}

TEST(XImu3Write, LostSaveEchoRestoresThePreviousSettings) {
  // Writes 1-3: the keys; 4: save, its echo and that of the retried save lost.
  test::FamilyProcess sim("x-imu3", {"--ximu3-lost-echoes-at-write", "4"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  auto dev = test::open_unnamed(sim.path("pty"), "factory=1");
  ASSERT_TRUE(dev) << dev.error().message;
  Device& d = **dev;
  auto st = d.read_calibration();
  ASSERT_TRUE(st);
  const auto before = flash_offset(sim.dir);
  auto w = d.write_calibration(moved(st->value), 1);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::kTimeout);
  EXPECT_TRUE(w.error().message.starts_with("commit: save: no echo")) << w.error().message;
  EXPECT_NE(w.error().message.find("the previous settings were restored"), std::string::npos) << w.error().message;
  auto after = d.read_calibration();
  ASSERT_TRUE(after);
  EXPECT_EQ(after->value, st->value);
  EXPECT_EQ(flash_offset(sim.dir), before);  // saved again with the old values
}

TEST(XImu3Write, DisconnectDuringTheWriteLeavesTheSavedSettings) {
  test::FamilyProcess sim("x-imu3", {"--reset-at-write", "2"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  auto dev = test::open_unnamed(sim.path("pty"), "factory=1");
  ASSERT_TRUE(dev) << dev.error().message;
  auto st = (*dev)->read_calibration();
  ASSERT_TRUE(st);
  const auto before = flash_offset(sim.dir);
  auto w = (*dev)->write_calibration(moved(st->value), 1);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::kDeviceGone) << w.error().message;
  EXPECT_TRUE(w.error().message.starts_with("stage: accelerometer_sensitivity: ")) << w.error().message;
  EXPECT_NE(w.error().message.find("it restarts with its previous (saved) settings"), std::string::npos)
      << w.error().message;
  EXPECT_TRUE((*dev)->gone());
  dev->reset();
  EXPECT_EQ(flash_offset(sim.dir), before);
  // Re-enumerated: the device answers with its saved (previous) settings.
  Result<std::unique_ptr<Device>> back = fail(ErrorCode::kTimeout, "not back");
  for (int i = 0; i < 50 && !back; ++i) {
    std::this_thread::sleep_for(100ms);
    back = test::open_unnamed(sim.path("pty"), "factory=1");
  }
  ASSERT_TRUE(back) << back.error().message;
  auto again = (*back)->read_calibration();
  ASSERT_TRUE(again);
  EXPECT_EQ(again->value, st->value);
}

}  // namespace
}  // namespace calib::drivers
