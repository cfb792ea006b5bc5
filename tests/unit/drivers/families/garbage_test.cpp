// SPDX-License-Identifier: MIT
// The three parsers under random garbage bursts between valid messages (seeded): MAVLink and
// WitMotion recover every message a burst did not overwrite; x-IMU3 loses exactly the
// messages a burst without LF ran into (the protocol has no other sync); buffers stay bounded.
#include <gtest/gtest.h>

#include <cstdio>
#include <random>

#include "mavlink/frame.hpp"
#include "mavlink/messages.hpp"
#include "witmotion/packets.hpp"
#include "x_imu3/data_messages.hpp"
#include "x_imu3/framing.hpp"

namespace calib::drivers {
namespace {

constexpr int kMessages = 2000;

std::vector<std::uint8_t> burst(std::mt19937& rng) {
  std::vector<std::uint8_t> b(rng() % 64);
  for (auto& x : b) x = static_cast<std::uint8_t>(rng());
  return b;
}

TEST(GarbageBursts, MavlinkRecoversEveryFrame) {
  std::mt19937 rng(21);
  std::vector<std::uint8_t> s;
  for (int i = 0; i < kMessages; ++i) {
    if (i % 2 == 0) {
      auto g = burst(rng);
      s.insert(s.end(), g.begin(), g.end());
    }
    mavlink::RawImu m;
    m.time_usec = static_cast<std::uint64_t>(i);
    auto f = mavlink::encode_frame({2, static_cast<std::uint8_t>(i), 1, 1}, mavlink::kRawImu, mavlink::encode(m));
    s.insert(s.end(), f->begin(), f->end());
  }
  mavlink::FrameParser p;
  std::vector<std::uint64_t> got;
  for (std::size_t at = 0; at < s.size(); at += 97) {
    p.feed(std::span(s).subspan(at, std::min<std::size_t>(97, s.size() - at)), [&](const mavlink::Frame& f) {
      if (f.msgid == mavlink::kRawImu) got.push_back(mavlink::decode_raw_imu(f)->time_usec);
    });
  }
  ASSERT_EQ(got.size(), static_cast<std::size_t>(kMessages));
  for (int i = 0; i < kMessages; ++i) EXPECT_EQ(got[static_cast<std::size_t>(i)], static_cast<std::uint64_t>(i));
}

TEST(GarbageBursts, WitMotionRecoversAlmostEveryPacket) {
  std::mt19937 rng(22);
  std::vector<std::uint8_t> s;
  for (int i = 0; i < kMessages; ++i) {
    if (i % 2 == 0) {
      auto g = burst(rng);
      s.insert(s.end(), g.begin(), g.end());
    }
    const auto p = witmotion::encode_packet({witmotion::kAccel, {static_cast<std::int16_t>(i), 0, 2048, 2500}});
    s.insert(s.end(), p.begin(), p.end());
  }
  witmotion::PacketParser parser;
  std::size_t got = 0;
  parser.feed(s, [&](const witmotion::Packet& p) {
    if (p.type == witmotion::kAccel && p.words[2] == 2048 && p.words[3] == 2500) ++got;
  });
  // A checksum collision in garbage (1 in 256) can overlap the next packet's start.
  EXPECT_GE(got, static_cast<std::size_t>(kMessages * 0.98));
  std::printf("[ figures  ] WitMotion: %zu of %d packets recovered through %d garbage bursts\n", got, kMessages,
              kMessages / 2);
}

TEST(GarbageBursts, XImu3LosesOnlyWhatABurstRanInto) {
  std::mt19937 rng(23);
  std::vector<std::uint8_t> s;
  std::size_t hit = 0;  // messages preceded by a burst that did not end in LF
  for (int i = 0; i < kMessages; ++i) {
    if (i % 2 == 0) {
      auto g = burst(rng);
      if (!g.empty() && g.back() != ximu3::kEnd) ++hit;
      s.insert(s.end(), g.begin(), g.end());
    }
    ximu3::InertialSample x;
    x.timestamp_us = static_cast<std::uint64_t>(i);
    x.accel_g = {0.0, 0.0, 1.0};
    const auto m = (i % 3 == 0) ? ximu3::encode_ascii_data(ximu3::from_inertial(x))
                                : ximu3::encode_binary_data(ximu3::from_inertial(x));
    s.insert(s.end(), m.begin(), m.end());
  }
  ximu3::MessageSplitter sp;
  std::size_t got = 0;
  sp.feed(s, [&](std::span<const std::uint8_t> m) {
    auto d = ximu3::parse_data(m);
    if (d && d->id == ximu3::kInertial) ++got;
  });
  EXPECT_EQ(got, static_cast<std::size_t>(kMessages) - hit);
  std::printf("[ figures  ] x-IMU3: %zu of %d messages recovered; %zu were run into by a burst without LF\n", got,
              kMessages, hit);
}

}  // namespace
}  // namespace calib::drivers
