// SPDX-License-Identifier: MIT
// COBS: round trips of random data (zeros included), the 253/254/255-byte run boundaries,
// all-zero input, in-place decoding, and rejection of malformed block sequences.
#include "calib/proto/cobs.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace calib::proto {
namespace {

std::vector<std::uint8_t> encode(const std::vector<std::uint8_t>& in) {
  std::vector<std::uint8_t> out(cobs_max_encoded_size(in.size()));
  auto n = cobs_encode(in, out);
  EXPECT_TRUE(n);
  out.resize(n ? *n : 0);
  return out;
}

std::vector<std::uint8_t> decode(const std::vector<std::uint8_t>& in) {
  std::vector<std::uint8_t> out(in.size());
  auto n = cobs_decode(in, out);
  EXPECT_TRUE(n) << (n ? "" : n.error().message);
  out.resize(n ? *n : 0);
  return out;
}

void expect_round_trip(const std::vector<std::uint8_t>& in) {
  const auto enc = encode(in);
  EXPECT_LE(enc.size(), cobs_max_encoded_size(in.size()));
  for (auto b : enc) ASSERT_NE(b, 0) << "encoded data contains the delimiter";
  EXPECT_EQ(decode(enc), in);
}

TEST(Cobs, KnownEncodings) {
  EXPECT_EQ(encode({}), (std::vector<std::uint8_t>{0x01}));
  EXPECT_EQ(encode({0x00}), (std::vector<std::uint8_t>{0x01, 0x01}));
  EXPECT_EQ(encode({0x00, 0x00}), (std::vector<std::uint8_t>{0x01, 0x01, 0x01}));
  EXPECT_EQ(encode({0x11, 0x22, 0x00, 0x33}), (std::vector<std::uint8_t>{0x03, 0x11, 0x22, 0x02, 0x33}));
  EXPECT_EQ(encode({0x11, 0x00, 0x00, 0x00}), (std::vector<std::uint8_t>{0x02, 0x11, 0x01, 0x01, 0x01}));
}

TEST(Cobs, RunBoundaries) {
  for (std::size_t run : {1U, 253U, 254U, 255U, 256U, 508U, 509U, 510U}) {
    std::vector<std::uint8_t> in(run, 0xAB);
    expect_round_trip(in);
    in.push_back(0);
    expect_round_trip(in);
    in.insert(in.begin(), 0);
    expect_round_trip(in);
  }
  // 254 non-zero bytes: one full 0xFF block, then a final empty block.
  const auto enc = encode(std::vector<std::uint8_t>(254, 0x01));
  ASSERT_EQ(enc.size(), 256U);
  EXPECT_EQ(enc.front(), 0xFF);
  EXPECT_EQ(enc.back(), 0x01);
}

TEST(Cobs, AllZeros) {
  for (std::size_t n : {1U, 2U, 254U, 255U, 506U}) expect_round_trip(std::vector<std::uint8_t>(n, 0));
}

TEST(Cobs, RandomRoundTrips) {
  std::mt19937 rng(11);
  for (int trial = 0; trial < 5000; ++trial) {
    std::vector<std::uint8_t> in(rng() % 1100);
    const unsigned zero_odds = 1 + rng() % 64;  // from mostly zeros to almost none
    for (auto& b : in) b = (rng() % zero_odds == 0) ? 0 : static_cast<std::uint8_t>(1 + rng() % 255);
    expect_round_trip(in);
  }
}

TEST(Cobs, DecodesInPlace) {
  std::mt19937 rng(12);
  std::vector<std::uint8_t> in(500);
  for (auto& b : in) b = static_cast<std::uint8_t>(rng() % 4 == 0 ? 0 : rng());
  auto buf = encode(in);
  auto n = cobs_decode(buf, buf);
  ASSERT_TRUE(n);
  buf.resize(*n);
  EXPECT_EQ(buf, in);
}

TEST(Cobs, RejectsMalformedInput) {
  std::vector<std::uint8_t> out(64);
  const std::vector<std::uint8_t> zero_code = {0x00, 0x01};
  EXPECT_FALSE(cobs_decode(zero_code, out));
  const std::vector<std::uint8_t> zero_inside = {0x03, 0x11, 0x00};
  EXPECT_FALSE(cobs_decode(zero_inside, out));
  const std::vector<std::uint8_t> past_end = {0x05, 0x11, 0x22};  // torn: promises 4 bytes
  EXPECT_FALSE(cobs_decode(past_end, out));
  std::vector<std::uint8_t> small(1);
  const std::vector<std::uint8_t> too_big = {0x03, 0x11, 0x22};
  EXPECT_FALSE(cobs_decode(too_big, small));
  std::vector<std::uint8_t> enc_out(2);
  const std::vector<std::uint8_t> in(10, 0x01);
  EXPECT_FALSE(cobs_encode(in, enc_out));
}

}  // namespace
}  // namespace calib::proto
