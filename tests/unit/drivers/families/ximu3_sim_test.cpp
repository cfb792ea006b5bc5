// SPDX-License-Identifier: MIT
// The x-IMU3 simulator (mock_device --family x-imu3) through a real pty, driven only by the
// driver-side x-IMU3 codec: ping and passive probe, key normalisation with the raw key
// echoed, the factory calibration read and inverted back to the truth's raw values at two
// rig poses, read-only keys outside factory mode, write → save → persisted, ASCII mode,
// the divisor as rate, and the faults (reset during save, refused write, lost reply).
#include <gtest/gtest.h>

#include <cstdio>
#include <optional>

#include "mock_harness.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"
#include "x_imu3/commands.hpp"
#include "x_imu3/data_messages.hpp"
#include "x_imu3/framing.hpp"
#include "x_imu3/probe.hpp"

namespace calib::drivers::ximu3 {
namespace {

using namespace std::chrono_literals;
using mock::test::read_json;
using test::FamilyProcess;
using test::RawPort;

class Client {
 public:
  explicit Client(const std::string& path) : port_(path) {}
  RawPort& port() { return port_; }
  // Sends {"key":value} and returns the response carrying exactly that key.
  std::optional<Result<CommandResponse>> command(const std::string& key, const nlohmann::json& value = nullptr,
                                                 std::chrono::milliseconds timeout = 1000ms) {
    port_.write(encode_command(key, value));
    std::optional<Result<CommandResponse>> got;
    port_.read_until(timeout, [&](std::span<const std::uint8_t> b) {
      splitter_.feed(b, [&](std::span<const std::uint8_t> m) {
        if (got || message_kind(m) != MessageKind::kCommand) return;
        auto r = parse_response(m);
        if (!r) return;
        auto v = match_response(*r, key);
        if (v) {
          got = *r;
        } else if (v.error().code == ErrorCode::kNak) {
          got = std::unexpected(v.error());
        }
      });
      return got.has_value();
    });
    return got;
  }
  std::vector<DataMessage> collect(std::chrono::milliseconds duration, char id = kInertial,
                                   std::size_t* ascii = nullptr) {
    std::vector<DataMessage> out;
    port_.read_until(duration, [&](std::span<const std::uint8_t> b) {
      splitter_.feed(b, [&](std::span<const std::uint8_t> m) {
        auto d = parse_data(m);
        if (d && d->id == id) {
          out.push_back(*d);
          if (ascii && message_kind(m) == MessageKind::kAscii) ++*ascii;
        }
      });
      return false;
    });
    return out;
  }

 private:
  RawPort port_;
  MessageSplitter splitter_;
};

std::array<double, 3> mean_raw(const std::vector<DataMessage>& msgs, const AccelCalibration& cal) {
  std::array<double, 3> m{};
  for (const auto& d : msgs) {
    const auto u = *uncalibrate(to_inertial(d)->accel_g, cal);
    for (std::size_t i = 0; i < 3; ++i) m[i] += u[i] / static_cast<double>(msgs.size());
  }
  return m;
}

AccelCalibration read_calibration(Client& c) {
  AccelCalibration cal;
  for (auto key : {kKeyMisalignment, kKeySensitivity, kKeyOffset}) {
    auto r = c.command(std::string(key));
    EXPECT_TRUE(r && *r) << key;
    if (r && *r) {
      EXPECT_TRUE(apply_calibration_response(**r, cal));
    }
  }
  return cal;
}

TEST(XImu3Sim, PingProbeCalibrationReadAndRawRecovery) {
  mock::test::TempDir rig_dir;
  FamilyProcess sim("x-imu3", {"--rig", rig_dir / "rig.sock"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = read_json(sim.path("truth.json"));
  Client c(sim.path("pty"));

  // Passive: the default stream (binary Inertial at 50 Hz) identifies the device.
  Probe passive;
  ProbeResult pr;
  c.port().read_until(1000ms, [&](std::span<const std::uint8_t> b) {
    pr = passive.feed(b);
    return pr.verdict != ProbeVerdict::kNeedMore;
  });
  EXPECT_EQ(pr.verdict, ProbeVerdict::kXImu3);
  auto ping = c.command("ping");
  ASSERT_TRUE(ping && *ping);
  auto p = parse_ping(**ping);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->interface, "USB");
  EXPECT_EQ(p->serial, truth["serial"].get<std::string>());

  // Keys match ignoring case and punctuation; the echo carries the key as sent.
  auto odd = c.command("Accelerometer Offset");
  ASSERT_TRUE(odd && *odd);
  EXPECT_EQ((*odd)->key, "Accelerometer Offset");

  const AccelCalibration cal = read_calibration(c);
  EXPECT_EQ(cal.sensitivity[0], truth["family"]["factory_calibration"]["accelerometer_sensitivity"][0].get<double>());

  // 50 Hz by default; the inverse of the device's own calibration gives back the raw value
  // the truth predicts, at rest and after a rig move.
  auto msgs = c.collect(1000ms);
  EXPECT_GE(msgs.size(), 45U);
  EXPECT_LE(msgs.size(), 55U);
  const double cpg = truth["family"]["counts_per_raw_unit"].get<double>();
  const std::vector<std::pair<std::string, Eigen::Vector3d>> poses{{"+z", Eigen::Vector3d(0, 0, 1)},
                                                                   {"-x", Eigen::Vector3d(-1, 0, 0)}};
  for (const auto& [pose, dir] : poses) {
    if (pose != "+z") {
      const nlohmann::json move = {{"cmd", "move"}, {"pose", pose}, {"duration_s", 0}};
      auto mv = mock::test::rig_request(rig_dir / "rig.sock", move);
      ASSERT_TRUE(mv.is_object()) << mv.dump();
      c.collect(100ms);
      msgs = c.collect(1000ms);
    }
    ASSERT_GE(msgs.size(), 40U);
    const auto m = mean_raw(msgs, cal);
    const Eigen::Vector3d u = test::expected_counts(truth, dir) / cpg;
    double worst = 0.0;
    for (std::size_t a = 0; a < 3; ++a) {
      EXPECT_NEAR(m[a], u[static_cast<Eigen::Index>(a)], 0.001) << pose << a;
      worst = std::max(worst, std::abs(m[a] - u[static_cast<Eigen::Index>(a)]));
    }
    std::printf("[ figures  ] x-IMU3 pose %s: %zu msgs/s, raw recovered vs truth: worst axis %.6f g\n", pose.c_str(),
                msgs.size(), worst);
  }
}

TEST(XImu3Sim, FactoryWriteSavePersistAndAscii) {
  FamilyProcess sim("x-imu3");
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  Client c(sim.path("pty"));
  const nlohmann::json offset = {0.01, -0.02, 0.03};
  auto ro = c.command(std::string(kKeyOffset), offset);
  ASSERT_TRUE(ro);
  ASSERT_FALSE(*ro);
  EXPECT_EQ(ro->error().code, ErrorCode::kNak);
  EXPECT_NE(ro->error().message.find("Read-only"), std::string::npos);
  auto unknown = c.command("no_such_setting", 1);
  ASSERT_TRUE(unknown);
  EXPECT_FALSE(*unknown);

  ASSERT_TRUE(c.command("factory") && true);
  auto w = c.command(std::string(kKeyOffset), offset);
  ASSERT_TRUE(w && *w);
  EXPECT_EQ((*w)->value, offset);
  auto bad = c.command(std::string(kKeySensitivity), {1.0, 1.0});
  ASSERT_TRUE(bad);
  EXPECT_FALSE(*bad);  // wrong shape
  auto save = c.command("save");
  ASSERT_TRUE(save && *save);
  EXPECT_EQ(read_json(sim.path("flash.json"))[std::string(kKeyOffset)], offset);

  // ASCII mode at divisor 4 (100 Hz), at once with apply.
  ASSERT_TRUE(c.command("binary_mode_enabled", false));
  ASSERT_TRUE(c.command("inertial_message_rate_divisor", 4));
  ASSERT_TRUE(c.command("apply"));
  c.collect(100ms);
  std::size_t ascii = 0;
  auto msgs = c.collect(1000ms, kInertial, &ascii);
  EXPECT_GE(msgs.size(), 90U);
  EXPECT_LE(msgs.size(), 110U);
  EXPECT_EQ(ascii, msgs.size());
  sim.proc->stop();

  // Power cycle: the saved offset is back, the unsaved ASCII mode is not.
  FamilyProcess again("x-imu3", {}, sim.path("flash.json"));
  ASSERT_TRUE(again.proc->wait_ready(5s));
  Client c2(again.path("pty"));
  auto r = c2.command(std::string(kKeyOffset));
  ASSERT_TRUE(r && *r);
  EXPECT_EQ((*r)->value, offset);
  EXPECT_EQ((**c2.command("binary_mode_enabled")).value, true);
}

TEST(XImu3Sim, ResetDuringSaveAndRefusedWrite) {
  FamilyProcess sim("x-imu3", {"--reset-at-write", "2"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  nlohmann::json before_value;
  {
    Client c(sim.path("pty"));
    before_value = (**c.command(std::string(kKeyOffset))).value;
    ASSERT_TRUE(c.command("factory"));
    ASSERT_TRUE(c.command(std::string(kKeyOffset), {0.1, 0.1, 0.1}));  // write 1
    EXPECT_FALSE(c.command("save", nullptr, 300ms));                   // write 2: reset, no ack
    EXPECT_TRUE(c.port().wait_hangup(1000ms));                         // the USB port vanishes
  }
  // Re-enumerated at the same --pty path after the reboot; retry like the driver will.
  ASSERT_TRUE(test::reopen(sim.path("pty"), 3000ms));
  Client c(sim.path("pty"));
  std::optional<Result<CommandResponse>> after;
  for (int i = 0; i < 4 && !after; ++i) after = c.command(std::string(kKeyOffset), nullptr, 500ms);
  ASSERT_TRUE(after && *after);
  EXPECT_EQ((*after)->value, before_value);  // nothing was saved
  sim.proc->stop();

  FamilyProcess nak("x-imu3", {"--nak-writes"});
  ASSERT_TRUE(nak.proc->wait_ready(5s));
  Client n(nak.path("pty"));
  ASSERT_TRUE(n.command("factory"));
  auto w = n.command(std::string(kKeyOffset), {0.1, 0.1, 0.1});
  ASSERT_TRUE(w);
  EXPECT_EQ(w->error().code, ErrorCode::kNak);
}

}  // namespace
}  // namespace calib::drivers::ximu3
