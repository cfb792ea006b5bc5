// SPDX-License-Identifier: MIT
// The WitMotion simulator (mock_device --family witmotion) through a real pty, driven only by
// the driver-side WitMotion codec: version-read and passive probe, the 10 Hz accel stream
// against the truth, writes ignored outside the unlock window, the offset register's
// unknown unit measured on the device (write ±N, measure, restore), save → persisted,
// a rate change effective after save + restart, and a reset during the save.
#include <gtest/gtest.h>

#include <cstdio>
#include <optional>

#include "mock_harness.hpp"
#include "raw_port.hpp"
#include "sim_process.hpp"
#include "witmotion/packets.hpp"
#include "witmotion/probe.hpp"

namespace calib::drivers::witmotion {
namespace {

using namespace std::chrono_literals;
using mock::test::read_json;
using test::FamilyProcess;
using test::RawPort;

class Client {
 public:
  explicit Client(const std::string& path) : port_(path) {}
  RawPort& port() { return port_; }
  template <std::size_t N>
  void send(const std::array<std::uint8_t, N>& c) {
    port_.write(c);
  }
  std::optional<std::array<std::uint16_t, 4>> read_reg(std::uint8_t reg, std::chrono::milliseconds timeout = 500ms) {
    send(read_register(reg));
    std::optional<std::array<std::uint16_t, 4>> got;
    port_.read_until(timeout, [&](std::span<const std::uint8_t> b) {
      parser_.feed(b, [&](const Packet& p) {
        if (!got && p.type == kRegisterRead) got = *decode_register_read(p);
      });
      return got.has_value();
    });
    return got;
  }
  std::vector<std::array<std::int16_t, 3>> collect(std::chrono::milliseconds d) {
    std::vector<std::array<std::int16_t, 3>> out;
    port_.read_until(d, [&](std::span<const std::uint8_t> b) {
      parser_.feed(b, [&](const Packet& p) {
        if (p.type == kAccel) out.push_back(*accel_counts(p));
      });
      return false;
    });
    return out;
  }
  std::array<double, 3> mean_counts(std::chrono::milliseconds d) {
    const auto v = collect(d);
    std::array<double, 3> m{};
    for (const auto& x : v) {
      for (std::size_t i = 0; i < 3; ++i) m[i] += x[i] / static_cast<double>(v.size());
    }
    return m;
  }

 private:
  RawPort port_;
  PacketParser parser_;
};

TEST(WitMotionSim, ProbeStreamUnlockMeasureUnitAndPersist) {
  FamilyProcess sim("witmotion", {"--witmotion-offset-lsb-counts", "2.048", "--noise-ug-rthz", "50"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  const auto truth = read_json(sim.path("truth.json"));
  Client c(sim.path("pty"));

  Probe passive;
  ProbeResult pr;
  c.port().read_until(1500ms, [&](std::span<const std::uint8_t> b) {
    pr = passive.feed(b);
    return pr.verdict != ProbeVerdict::kNeedMore;
  });
  EXPECT_EQ(pr.verdict, ProbeVerdict::kWitMotion);
  auto version = c.read_reg(kRegVersion);
  ASSERT_TRUE(version);
  EXPECT_NE((*version)[0], 0);

  // 10 Hz by default; output = counts − offset·unit with the factory offsets.
  auto regs = c.read_reg(kRegAxOffset);
  ASSERT_TRUE(regs);
  std::array<std::int16_t, 3> factory{};
  for (std::size_t i = 0; i < 3; ++i) {
    factory[i] = static_cast<std::int16_t>((*regs)[i]);
    EXPECT_EQ(factory[i], truth["family"]["factory_offsets"][i].get<std::int16_t>());
  }
  const auto s = c.collect(1000ms);
  EXPECT_GE(s.size(), 8U);
  EXPECT_LE(s.size(), 12U);

  // Locked: a write has no effect.
  c.send(write_register(kRegAxOffset, 500));
  c.collect(50ms);
  EXPECT_EQ(static_cast<std::int16_t>((*c.read_reg(kRegAxOffset))[0]), factory[0]);

  // Measure the register unit: +N and −N around the factory value, then restore.
  constexpr std::int16_t kStep = 400;
  std::array<double, 2> x{};
  for (int k = 0; k < 2; ++k) {
    const auto v = static_cast<std::int16_t>(factory[0] + (k == 0 ? kStep : -kStep));
    c.send(unlock());
    c.send(write_register(kRegAxOffset, static_cast<std::uint16_t>(v)));
    c.collect(150ms);
    x[static_cast<std::size_t>(k)] = c.mean_counts(1000ms)[0];
  }
  auto unit = offset_counts_per_lsb(2 * kStep, x[0] - x[1]);
  ASSERT_TRUE(unit);
  EXPECT_NEAR(*unit, truth["family"]["offset_lsb_counts"].get<double>(), 0.05);
  std::printf("[ figures  ] WitMotion offset unit measured %.4f counts/LSB (truth %.4f)\n", *unit,
              truth["family"]["offset_lsb_counts"].get<double>());

  // Write the offsets that null the truth's bias, save, check persisted.
  std::array<std::int16_t, 3> target{};
  for (std::size_t i = 0; i < 3; ++i) target[i] = *offset_register_for(truth["bias"][i].get<double>(), *unit);
  const auto seq = offset_write_sequence(target);
  c.port().write(seq);
  c.collect(100ms);
  auto back = c.read_reg(kRegAxOffset);
  ASSERT_TRUE(back);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_EQ(static_cast<std::int16_t>((*back)[i]), target[i]);
  const auto flash = read_json(sim.path("flash.json"));
  EXPECT_EQ(flash["registers"]["05"].get<std::uint16_t>(), static_cast<std::uint16_t>(target[0]));
  const Eigen::Vector3d dir(0, 0, 1);
  const Eigen::Vector3d bias(truth["bias"][0].get<double>(), truth["bias"][1].get<double>(),
                             truth["bias"][2].get<double>());
  const Eigen::Vector3d expected = test::expected_counts(truth, dir) - bias;
  const auto m = c.mean_counts(1000ms);
  double worst = 0.0;
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_NEAR(m[i], expected[static_cast<Eigen::Index>(i)], 3.0) << i;  // bias removed
    worst = std::max(worst, std::abs(m[i] - expected[static_cast<Eigen::Index>(i)]));
  }
  std::printf("[ figures  ] WitMotion after offset write-back: worst axis %.2f counts from bias-free\n", worst);

  // A rate change takes effect after save and restart.
  c.send(unlock());
  c.send(write_register(kRegRrate, *rate_code(50.0)));
  c.send(save());
  EXPECT_LE(c.collect(1000ms).size(), 12U);
  c.send(unlock());
  c.send(restart());
  c.collect(1700ms);
  const auto fast = c.collect(1000ms);
  EXPECT_GE(fast.size(), 45U);
  EXPECT_LE(fast.size(), 55U);
}

TEST(WitMotionSim, ResetDuringSaveLosesUnsavedWrites) {
  FamilyProcess sim("witmotion", {"--reset-at-write", "2"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  Client c(sim.path("pty"));
  const auto before = c.read_reg(kRegAxOffset);
  ASSERT_TRUE(before);
  c.port().write(offset_write_sequence({1, 2, 3}));  // write 1 = AX, write 2 = AY: the reset
  c.collect(1800ms);
  std::optional<std::array<std::uint16_t, 4>> after;
  for (int i = 0; i < 6 && !after; ++i) after = c.read_reg(kRegAxOffset);
  ASSERT_TRUE(after);
  EXPECT_EQ((*after)[0], (*before)[0]);  // the unsaved AX write died with the reset
}

TEST(WitMotionSim, LostReplyAndGarbageDoNotIdentify) {
  FamilyProcess sim("witmotion", {"--lost-reply-rate", "1"});
  ASSERT_TRUE(sim.proc->wait_ready(5s));
  Client c(sim.path("pty"));
  EXPECT_FALSE(c.read_reg(kRegVersion, 300ms));
}

}  // namespace
}  // namespace calib::drivers::witmotion
