// SPDX-License-Identifier: MIT
// The ArduPilot and PX4 simulators (mock_device --family mavlink-*) through a real pty,
// driven only by the driver-side MAVLink codec: passive probe, parameter read, IMU streaming
// at a requested interval with the board's own correction, PARAM_SET echo and persistence
// (ArduPilot at once, PX4 by autosave or PREFLIGHT_STORAGE), the read-only ID, and the
// fault hooks (lost echo, reset during a write, refused write).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <optional>
#include <thread>

#include "mavlink/frame.hpp"
#include "mavlink/messages.hpp"
#include "mavlink/params.hpp"
#include "mavlink/probe.hpp"
#include "mock_harness.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"

namespace calib::drivers::mavlink {
namespace {

using namespace std::chrono_literals;
using mock::test::read_json;
using test::RawPort;

class MavClient {
 public:
  explicit MavClient(const std::string& path) : port_(path) {}
  bool ok() const { return port_.ok(); }
  RawPort& port() { return port_; }

  void send(std::uint32_t msgid, const std::vector<std::uint8_t>& payload) {
    auto f = encode_frame({2, seq_++, 255, 190}, msgid, payload);
    ASSERT_TRUE(f);
    port_.write(*f);
  }
  // The next frame that satisfies pred, within timeout.
  std::optional<Frame> wait(std::chrono::milliseconds timeout, const std::function<bool(const Frame&)>& pred) {
    std::optional<Frame> got;
    for (std::size_t i = 0; i < queue_.size(); ++i) {
      if (pred(queue_[i])) {
        got = queue_[i];
        queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(i) + 1);
        return got;
      }
    }
    queue_.clear();
    port_.read_until(timeout, [&](std::span<const std::uint8_t> b) {
      parser_.feed(b, [&](const Frame& f) {
        if (got) {
          queue_.push_back(f);
        } else if (pred(f)) {
          got = f;
        }
      });
      return got.has_value();
    });
    return got;
  }
  std::optional<ParamValue> read_param(const std::string& name, std::chrono::milliseconds timeout = 1000ms) {
    send(kParamRequestRead, *encode(ParamRequestRead{1, 1, name, -1}));
    auto f = wait(timeout,
                  [&](const Frame& f) { return f.msgid == kParamValue && decode_param_value(f)->param_id == name; });
    if (!f) return std::nullopt;
    return *decode_param_value(*f);
  }
  std::optional<ParamValue> set_param(const std::string& name, float value, std::uint8_t type = kParamTypeReal32,
                                      std::chrono::milliseconds timeout = 1000ms) {
    send(kParamSet, *encode(ParamSet{1, 1, name, value, type}));
    auto f = wait(timeout,
                  [&](const Frame& f) { return f.msgid == kParamValue && decode_param_value(f)->param_id == name; });
    if (!f) return std::nullopt;
    return *decode_param_value(*f);
  }
  std::optional<CommandAck> command(const CommandLong& c) {
    send(kCommandLong, encode(c));
    auto f = wait(
        1000ms, [&](const Frame& f) { return f.msgid == kCommandAck && decode_command_ack(f)->command == c.command; });
    if (!f) return std::nullopt;
    return *decode_command_ack(*f);
  }
  // Collects IMU accel (m/s²) of message msgid for `duration`.
  std::vector<std::array<double, 3>> collect(std::uint32_t msgid, std::chrono::milliseconds duration) {
    std::vector<std::array<double, 3>> out;
    wait(duration, [&](const Frame& f) {
      if (f.msgid != msgid) return false;
      if (msgid == kHighresImu) {
        auto h = decode_highres_imu(f);
        out.push_back({h->acc_mps2[0], h->acc_mps2[1], h->acc_mps2[2]});
      } else if (msgid == kRawImu) {
        auto r = decode_raw_imu(f);
        out.push_back({r->acc[0] * 9.80665e-3, r->acc[1] * 9.80665e-3, r->acc[2] * 9.80665e-3});
      } else {
        auto s = decode_scaled_imu(f);
        out.push_back({s->acc_mg[0] * 9.80665e-3, s->acc_mg[1] * 9.80665e-3, s->acc_mg[2] * 9.80665e-3});
      }
      return false;
    });
    return out;
  }

 private:
  RawPort port_;
  FrameParser parser_;
  std::vector<Frame> queue_;
  std::uint8_t seq_ = 0;
};

std::array<double, 3> mean(const std::vector<std::array<double, 3>>& v) {
  std::array<double, 3> m{};
  for (const auto& x : v) {
    for (std::size_t i = 0; i < 3; ++i) m[i] += x[i] / static_cast<double>(v.size());
  }
  return m;
}

using Sim = test::FamilyProcess;

ProbeResult probe(RawPort& port) {
  Probe p;
  ProbeResult r;
  port.read_until(2500ms, [&](std::span<const std::uint8_t> b) {
    r = p.feed(b);
    return r.verdict != ProbeVerdict::kNeedMore;
  });
  return r;
}

TEST(MavlinkSim, ArduPilotProbeStreamZeroAndWriteBack) {
  Sim sim("mavlink-ardupilot");
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = read_json(sim.dir / "truth.json");
  MavClient c(sim.dir / "pty");
  ASSERT_TRUE(c.ok());
  const auto r = probe(c.port());
  EXPECT_EQ(r.verdict, ProbeVerdict::kArduPilot);
  EXPECT_EQ(r.sysid, 1);

  // The board starts with its old calibration.
  const auto names = *accel_param_names(Autopilot::kArduPilot, 0);
  auto old = c.read_param(names.offset[0]);
  ASSERT_TRUE(old);
  EXPECT_FLOAT_EQ(old->value, truth["family"]["old_calibration"][names.offset[0]].get<float>());

  // Stream RAW_IMU at 100 Hz; measure the rate.
  auto ack = c.command(set_message_interval(1, 1, kRawImu, 10000.0f));
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->result, kResultAccepted);
  auto samples = c.collect(kRawImu, 1000ms);
  EXPECT_GE(samples.size(), 85U);
  EXPECT_LE(samples.size(), 115U);
  EXPECT_EQ(c.command(set_message_interval(1, 1, kHighresImu, 10000.0f))->result, kResultUnsupported);

  // Zero the board's correction for the session: RAW_IMU then carries the raw value.
  for (std::size_t a = 0; a < 3; ++a) {
    auto e = c.set_param(names.offset[a], 0.0f);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->value, 0.0f);
    e = c.set_param(names.scale[a], 1.0f);
    ASSERT_TRUE(e);
    EXPECT_EQ(e->value, 1.0f);
  }
  samples = c.collect(kRawImu, 1000ms);
  ASSERT_GE(samples.size(), 50U);
  const auto m = mean(samples);
  const Eigen::Vector3d u =
      test::expected_counts(truth, Eigen::Vector3d::UnitZ()) / truth["family"]["counts_per_raw_unit"].get<double>();
  double worst = 0.0;
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_NEAR(m[a], u[static_cast<Eigen::Index>(a)], 0.004) << a;  // mG quantum
    worst = std::max(worst, std::abs(m[a] - u[static_cast<Eigen::Index>(a)]));
  }
  std::printf("[ figures  ] ArduPilot RAW_IMU zeroed, 1 s mean vs truth raw: worst axis %.5f m/s^2\n", worst);

  // Write-back: echoed, persisted at once (ArduPilot saves on every PARAM_SET).
  auto e = c.set_param(names.offset[2], 0.125f);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->value, 0.125f);
  EXPECT_EQ(read_json(sim.dir / "flash.json")["params"][names.offset[2]].get<double>(), 0.125);
  // INS_ACC_ID is read-only: the echo carries the unchanged id.
  auto id = c.read_param(names.id);
  ASSERT_TRUE(id);
  EXPECT_EQ(id->param_type, kParamTypeInt32);
  EXPECT_EQ(param_int_from_float(id->value, Autopilot::kArduPilot), 2753028);
  auto denied = c.set_param(names.id, 1.0f, kParamTypeInt32);
  ASSERT_TRUE(denied);
  EXPECT_EQ(denied->value, id->value);
  // Unknown names get no reply.
  EXPECT_FALSE(c.set_param("INS_NO_SUCH", 1.0f, kParamTypeReal32, 300ms));
  sim.proc->stop();

  // Power cycle on the same flash: the written values survive.
  Sim again("mavlink-ardupilot", {}, sim.dir / "flash.json");
  ASSERT_TRUE(again.proc->wait_ready(5s));
  MavClient c2(again.dir / "pty");
  auto kept = c2.read_param(names.offset[2]);
  ASSERT_TRUE(kept);
  EXPECT_EQ(kept->value, 0.125f);
}

TEST(MavlinkSim, Px4AutosaveStorageAndIntegerIds) {
  Sim sim("mavlink-px4", {"--imus", "2"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = read_json(sim.dir / "truth.json");
  ASSERT_TRUE(truth.is_array());
  ASSERT_EQ(truth.size(), 2U);
  MavClient c(sim.dir / "pty");
  EXPECT_EQ(probe(c.port()).verdict, ProbeVerdict::kPx4);

  const auto n1 = *accel_param_names(Autopilot::kPx4, 1);
  auto id = c.read_param(n1.id);
  ASSERT_TRUE(id);
  EXPECT_EQ(param_int_from_float(id->value, Autopilot::kPx4), 2753028 + 256);

  // HIGHRES_IMU of both instances, told apart by id.
  ASSERT_EQ(c.command(set_message_interval(1, 1, kHighresImu, 20000.0f))->result, kResultAccepted);
  std::array<int, 2> per_id{};
  c.wait(1000ms, [&](const Frame& f) {
    if (f.msgid == kHighresImu) ++per_id[decode_highres_imu(f)->id % 2];
    return false;
  });
  EXPECT_GE(per_id[0], 40);
  EXPECT_GE(per_id[1], 40);

  // Zeroed for the session, HIGHRES_IMU of instance 0 is the truth's raw m/s².
  const auto n0 = *accel_param_names(Autopilot::kPx4, 0);
  for (std::size_t a = 0; a < 3; ++a) {
    ASSERT_TRUE(c.set_param(n0.offset[a], 0.0f));
    ASSERT_TRUE(c.set_param(n0.scale[a], 1.0f));
  }
  std::vector<std::array<double, 3>> hr;
  c.wait(1000ms, [&](const Frame& f) {
    if (f.msgid == kHighresImu && decode_highres_imu(f)->id == 0) {
      const auto h = *decode_highres_imu(f);
      hr.push_back({h.acc_mps2[0], h.acc_mps2[1], h.acc_mps2[2]});
    }
    return false;
  });
  ASSERT_GE(hr.size(), 40U);
  const auto m0 = mean(hr);
  const Eigen::Vector3d u0 = test::expected_counts(truth[0], Eigen::Vector3d::UnitZ()) /
                             truth[0]["family"]["counts_per_raw_unit"].get<double>();
  // 4σ of a mean: 150 µg/√Hz at 50 Hz is 0.75 mg per sample.
  const double tol = 4.0 * 150e-6 * std::sqrt(25.0) * 9.80665 / std::sqrt(static_cast<double>(hr.size()));
  double worst = 0.0;
  for (std::size_t a = 0; a < 3; ++a) {
    EXPECT_NEAR(m0[a], u0[static_cast<Eigen::Index>(a)], tol) << a;
    worst = std::max(worst, std::abs(m0[a] - u0[static_cast<Eigen::Index>(a)]));
  }
  std::printf("[ figures  ] PX4 HIGHRES_IMU zeroed, 1 s mean vs truth raw: worst axis %.5f m/s^2\n", worst);

  // PARAM_SET: echoed at once, persisted by autosave ≥ 300 ms later.
  auto e = c.set_param(n1.offset[0], 0.25f);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->value, 0.25f);
  EXPECT_NE(read_json(sim.dir / "flash.json")["params"][n1.offset[0]].get<double>(), 0.25);
  std::this_thread::sleep_for(2500ms);  // autosave: ≥ 300 ms after the set, ≥ 2 s after the last save
  EXPECT_EQ(read_json(sim.dir / "flash.json")["params"][n1.offset[0]].get<double>(), 0.25);
  // PREFLIGHT_STORAGE(1) saves at once.
  ASSERT_TRUE(c.set_param(n1.scale[0], 1.0f));
  CommandLong store;
  store.target_system = 1;
  store.target_component = 1;
  store.command = kCmdPreflightStorage;
  store.param[0] = 1.0f;
  auto ack = c.command(store);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->result, kResultAccepted);
  EXPECT_EQ(read_json(sim.dir / "flash.json")["params"][n1.scale[0]].get<double>(), 1.0);
}

TEST(MavlinkSim, ResetDuringWriteLosesTheWriteAndReboots) {
  mock::test::TempDir stats_dir;
  Sim sim("mavlink-ardupilot", {"--reset-at-write", "2", "--stats-out", stats_dir / "stats.json"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto names = *accel_param_names(Autopilot::kArduPilot, 0);
  std::optional<ParamValue> before;
  {
    MavClient c(sim.path("pty"));
    ASSERT_TRUE(c.set_param(names.offset[0], 0.5f));
    before = c.read_param(names.offset[1]);
    ASSERT_TRUE(before);
    EXPECT_FALSE(c.set_param(names.offset[1], 0.5f, kParamTypeReal32, 300ms));  // the board reset: no echo
    // The Pixhawk's USB CDC port vanishes while it reboots.
    EXPECT_TRUE(c.port().wait_hangup(1000ms));
  }
  // It comes back at the same --pty path: heartbeats again; the first write survived, the second not.
  ASSERT_TRUE(test::reopen(sim.path("pty"), 3000ms));
  MavClient c(sim.path("pty"));
  ASSERT_TRUE(c.wait(2000ms, [](const Frame& f) { return f.msgid == kHeartbeat; }));
  auto v0 = c.read_param(names.offset[0]);
  auto v1 = c.read_param(names.offset[1]);
  ASSERT_TRUE(v0 && v1);
  EXPECT_EQ(v0->value, 0.5f);
  EXPECT_EQ(v1->value, before->value);
  sim.proc->stop();
  const auto stats = read_json(stats_dir / "stats.json");
  ASSERT_TRUE(stats.is_object());
  EXPECT_EQ(stats["family"], "mavlink-ardupilot");
  EXPECT_EQ(stats["devices"][0]["resets"], 1);
  EXPECT_EQ(stats["devices"][0]["reconnects"], 1);
}

TEST(MavlinkSim, LostEchoAndRefusedWrite) {
  Sim lost("mavlink-ardupilot", {"--lost-reply-rate", "1"});
  ASSERT_TRUE(lost.proc->wait_ready(5s));
  MavClient c(lost.dir / "pty");
  const auto names = *accel_param_names(Autopilot::kArduPilot, 0);
  EXPECT_FALSE(c.set_param(names.scale[0], 1.0f, kParamTypeReal32, 500ms));
  // The value was stored even though its echo was lost: a retry's echo would confirm it.
  EXPECT_EQ(read_json(lost.dir / "flash.json")["params"][names.scale[0]].get<double>(), 1.0);
  lost.proc->stop();

  Sim nak("mavlink-px4", {"--nak-writes"});
  ASSERT_TRUE(nak.proc->wait_ready(5s));
  MavClient n(nak.dir / "pty");
  const auto p = *accel_param_names(Autopilot::kPx4, 0);
  auto old = n.read_param(p.offset[0]);
  ASSERT_TRUE(old);
  auto e = n.set_param(p.offset[0], 0.0f);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->value, old->value);  // the echo says "not stored"
}

TEST(MavlinkSim, FamilyOptionsAreValidated) {
  test::FamilyProcess bad("mavlink-px4", {"--fixture", "2"});
  EXPECT_FALSE(bad.proc->wait_ready(2s));
  EXPECT_EQ(bad.proc->wait_exit(2s), 2);
  test::FamilyProcess unknown("mavlink-inav");
  EXPECT_FALSE(unknown.proc->wait_ready(2s));
  EXPECT_NE(unknown.proc->wait_exit(2s).value_or(0), 0);
}

}  // namespace
}  // namespace calib::drivers::mavlink
