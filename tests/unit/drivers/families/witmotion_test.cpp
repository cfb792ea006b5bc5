// SPDX-License-Identifier: MIT
// WitMotion codec: the real WT901SD packet of device-protocols §2.1 decodes and re-encodes
// byte for byte; the command vectors of §2.2/§2.3; resync after torn packets and bad sums;
// rate/range codes; the register-unit measurement; the probe classifier.
#include <gtest/gtest.h>

#include <random>

#include "hex.hpp"
#include "witmotion/packets.hpp"
#include "witmotion/probe.hpp"

namespace calib::drivers::witmotion {
namespace {

using test::hex;

const std::vector<std::uint8_t> kRealAccel = hex("55 51 03 00 0B 00 4D 08 DE 09 F0");

template <std::size_t N>
std::vector<std::uint8_t> vec(const std::array<std::uint8_t, N>& a) {
  return {a.begin(), a.end()};
}

std::vector<Packet> parse_all(std::span<const std::uint8_t> s, PacketParser* parser = nullptr) {
  PacketParser local;
  PacketParser& p = parser ? *parser : local;
  std::vector<Packet> out;
  p.feed(s, [&](const Packet& k) { out.push_back(k); });
  return out;
}

TEST(WitMotionVectors, RealWt901AccelPacket) {
  EXPECT_EQ(checksum(kRealAccel), 0xF0);
  auto packets = parse_all(kRealAccel);
  ASSERT_EQ(packets.size(), 1U);
  auto a = decode_accel(packets[0]);
  ASSERT_TRUE(a);
  EXPECT_NEAR(a->accel_g[0], 0.00146, 5e-6);
  EXPECT_NEAR(a->accel_g[1], 0.00537, 5e-6);
  EXPECT_NEAR(a->accel_g[2], 1.0376, 5e-5);
  EXPECT_NEAR(a->temperature_c, 25.26, 1e-9);
  EXPECT_EQ(vec(encode_packet(packets[0])), kRealAccel);
  auto c = accel_counts(packets[0]);
  ASSERT_TRUE(c);
  EXPECT_EQ((*c)[2], 2125);
}

TEST(WitMotionPackets, AngleCarriesTheVersion) {
  const Packet angle{kAngle, {16384, -8192, 0, 0x5B24}};
  const auto wire = encode_packet(angle);
  auto packets = parse_all(wire);
  ASSERT_EQ(packets.size(), 1U);
  auto a = decode_angle(packets[0]);
  ASSERT_TRUE(a);
  EXPECT_DOUBLE_EQ(a->roll_pitch_yaw_deg[0], 90.0);
  EXPECT_DOUBLE_EQ(a->roll_pitch_yaw_deg[1], -45.0);
  EXPECT_EQ(a->version, 0x5B24);
  EXPECT_FALSE(decode_angle(Packet{kAccel, {}}));
  EXPECT_FALSE(decode_accel(angle));
}

TEST(WitMotionVectors, CommandsByteForByte) {
  EXPECT_EQ(vec(unlock()), hex("FF AA 69 88 B5"));
  EXPECT_EQ(vec(save()), hex("FF AA 00 00 00"));
  EXPECT_EQ(vec(restart()), hex("FF AA 00 FF 00"));
  EXPECT_EQ(vec(read_register(kRegVersion)), hex("FF AA 27 2E 00"));
  EXPECT_EQ(vec(read_register(kRegAxOffset)), hex("FF AA 27 05 00"));
  EXPECT_EQ(vec(write_register(kRegAxOffset, 100)), hex("FF AA 05 64 00"));
  EXPECT_EQ(vec(write_register(kRegCalsw, 1)), hex("FF AA 01 01 00"));
  EXPECT_EQ(offset_write_sequence({100, -2, 0}),
            hex("FF AA 69 88 B5 FF AA 05 64 00 FF AA 06 FE FF FF AA 07 00 00 FF AA 00 00 00"));
}

TEST(WitMotionParser, ResyncsAfterTornPacketsAndBadSums) {
  std::vector<std::uint8_t> s = hex("4D 08 DE 09 F0 55 55");  // tail of a torn packet
  auto bad = kRealAccel;
  bad[4] ^= 0x40;
  s.insert(s.end(), bad.begin(), bad.end());
  s.insert(s.end(), kRealAccel.begin(), kRealAccel.end());
  Packet reply{kRegisterRead, {0x1234, 0, 0, 0}};
  const auto r = encode_packet(reply);
  s.insert(s.end(), r.begin(), r.end());
  for (std::size_t chunk : {std::size_t{1}, std::size_t{5}, s.size()}) {
    PacketParser p;
    std::vector<Packet> got;
    for (std::size_t at = 0; at < s.size(); at += chunk) {
      p.feed(std::span(s).subspan(at, std::min(chunk, s.size() - at)), [&](const Packet& k) { got.push_back(k); });
    }
    ASSERT_EQ(got.size(), 2U) << chunk;
    EXPECT_EQ(got[0].type, kAccel);
    auto regs = decode_register_read(got[1]);
    ASSERT_TRUE(regs);
    EXPECT_EQ((*regs)[0], 0x1234);
    EXPECT_GE(p.stats().checksum_errors, 1U);
  }
}

TEST(WitMotionCodes, RatesRangesAndOffsetUnit) {
  EXPECT_EQ(rate_code(10.0), 6);
  EXPECT_EQ(rate_code(200.0), 0x0B);
  EXPECT_FALSE(rate_code(150.0));
  EXPECT_EQ(rate_hz(9), 100.0);
  EXPECT_FALSE(rate_hz(0x0A));
  EXPECT_EQ(accel_range_g(3), 16.0);
  EXPECT_EQ(accel_range_g(0), 2.0);
  EXPECT_FALSE(accel_range_g(4));
  // +1000 LSB lowered the output by 2048 counts (1 g at 16 g range): 2.048 counts per LSB (1 mg).
  auto k = offset_counts_per_lsb(1000, -2048.0);
  ASSERT_TRUE(k);
  EXPECT_DOUBLE_EQ(*k, 2.048);
  EXPECT_EQ(offset_counts_per_lsb(1000, +2048.0).error().code, ErrorCode::kVerifyFailed);
  EXPECT_FALSE(offset_counts_per_lsb(0, 10.0));
  auto reg = offset_register_for(102.4, 2.048);
  ASSERT_TRUE(reg);
  EXPECT_EQ(*reg, 50);
  EXPECT_FALSE(offset_register_for(1e9, 2.048));
}

TEST(WitMotionProbe, VersionReplyOrStreamIdentify) {
  Probe v;
  Packet reply{kRegisterRead, {0x1A2B, 0, 0, 0}};
  const auto r = encode_packet(reply);
  auto res = v.feed(r);
  EXPECT_EQ(res.verdict, ProbeVerdict::kWitMotion);
  EXPECT_EQ(res.version, 0x1A2B);

  Probe s;
  std::vector<std::uint8_t> stream = hex("DE 09");
  for (int i = 0; i < 4; ++i) stream.insert(stream.end(), kRealAccel.begin(), kRealAccel.end());
  EXPECT_EQ(s.feed(stream).verdict, ProbeVerdict::kWitMotion);
}

TEST(WitMotionProbe, GarbageTextAndMavlinkAreNot) {
  std::mt19937 rng(5);
  std::vector<std::uint8_t> junk(1100);
  for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
  Probe g;
  EXPECT_EQ(g.feed(junk).verdict, ProbeVerdict::kNotWitMotion);
  std::string t;
  while (t.size() < 1100) t += "U,1,0.0000\n";  // 'U' = 0x55
  Probe x;
  EXPECT_EQ(x.feed(std::span(reinterpret_cast<const std::uint8_t*>(t.data()), t.size())).verdict,
            ProbeVerdict::kNotWitMotion);
  Probe m;
  std::vector<std::uint8_t> hb;
  for (int i = 0; i < 70; ++i) {
    auto f = hex("FE 09 4E 01 01 00 00 00 00 00 02 03 51 04 03 1C 7F");
    hb.insert(hb.end(), f.begin(), f.end());
  }
  EXPECT_EQ(m.feed(hb).verdict, ProbeVerdict::kNotWitMotion);
}

// The highest rate the link carries: 90 % of baud/10 bytes/s over 11 bytes per selected packet.
TEST(WitMotionPackets, HighestRateCodeFitsTheBaud) {
  EXPECT_EQ(highest_rate_code(0x000E, 2), std::optional<std::uint8_t>(7));     // 9600, 3 types: 26 Hz → 20
  EXPECT_EQ(highest_rate_code(0x0002, 2), std::optional<std::uint8_t>(8));     // 9600, accel only: 78 Hz → 50
  EXPECT_EQ(highest_rate_code(0x000E, 1), std::optional<std::uint8_t>(6));     // 4800: 13 Hz → 10
  EXPECT_EQ(highest_rate_code(0x0002, 6), std::optional<std::uint8_t>(0x0B));  // 115200: the 200 Hz cap
  EXPECT_EQ(highest_rate_code(0x000E, 0), std::nullopt);                       // unknown baud code
  EXPECT_EQ(highest_rate_code(0x0000, 2), std::nullopt);                       // nothing streamed
}

}  // namespace
}  // namespace calib::drivers::witmotion
