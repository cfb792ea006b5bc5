// SPDX-License-Identifier: MIT
// Message payload codecs: round trips, limits, and robustness. Every parser is fed
// truncated, overlong, random and mutated payloads; it must return an error or a value,
// never crash, and any payload it accepts must re-encode to exactly the same bytes
// (parsers accept only canonical encodings, so nothing is silently reinterpreted).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include "calib/proto/wire.hpp"
#include "golden_cases.hpp"

namespace calib::proto {
namespace {

using Bytes = std::vector<std::uint8_t>;

Bytes bytes(const PayloadBuffer& buf, std::size_t n) {
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)};
}

// Parses `p` as message type `t`; on success re-encodes it. Returns nullopt on a parse error.
std::optional<Bytes> parse_and_reencode(MsgType t, std::span<const std::uint8_t> p) {
  PayloadBuffer buf{};
  switch (t) {
    case MsgType::kInfo: {
      auto v = parse_info(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_info(*v, buf));
    }
    case MsgType::kSamples: {
      SampleBatch b;
      if (!parse_samples(p, b)) return std::nullopt;
      auto n = encode_samples(b, buf);
      EXPECT_TRUE(n);
      return bytes(buf, n ? *n : 0);
    }
    case MsgType::kCalStage: {
      auto v = parse_cal_record(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_cal_record(*v, buf));
    }
    case MsgType::kCalInfo: {
      auto v = parse_cal_info(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_cal_info(*v, buf));
    }
    case MsgType::kSetRate: {
      auto v = parse_u32(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_u32(*v, buf));
    }
    case MsgType::kSetOutputMode: {
      auto v = parse_output_mode(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_output_mode(*v, buf));
    }
    case MsgType::kAck: {
      auto v = parse_ack(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_ack(*v, buf));
    }
    case MsgType::kNak: {
      auto v = parse_nak(p);
      if (!v) return std::nullopt;
      return bytes(buf, encode_nak(*v, buf));
    }
    default:
      ADD_FAILURE() << "no parser for " << msg_type_name(t);
      return std::nullopt;
  }
}

struct Valid {
  MsgType type;
  Bytes payload;
};

std::vector<Valid> valid_payloads() {
  std::vector<Valid> v;
  for (const auto& c : golden::all_cases()) {
    if (c.payload.empty() || c.type == MsgType::kCalCommit || c.type == MsgType::kCalConfirm) continue;
    v.push_back({c.type, c.payload});
  }
  PayloadBuffer buf{};
  SampleBatch full;
  full.count = static_cast<std::uint8_t>(max_samples_per_batch(0));
  v.push_back({MsgType::kSamples, bytes(buf, *encode_samples(full, buf))});
  return v;
}

TEST(Payload, ValidPayloadsRoundTrip) {
  for (const auto& p : valid_payloads()) {
    auto re = parse_and_reencode(p.type, p.payload);
    ASSERT_TRUE(re) << msg_type_name(p.type);
    EXPECT_EQ(*re, p.payload) << msg_type_name(p.type);
  }
}

TEST(Payload, TruncatedAndOverlongAreRejected) {
  for (const auto& p : valid_payloads()) {
    for (std::size_t n = 0; n < p.payload.size(); ++n) {
      EXPECT_FALSE(parse_and_reencode(p.type, std::span(p.payload).first(n))) << msg_type_name(p.type) << " len " << n;
    }
    for (std::size_t extra = 1; extra <= 8; ++extra) {
      Bytes longer = p.payload;
      longer.resize(longer.size() + extra, 0);
      EXPECT_FALSE(parse_and_reencode(p.type, longer)) << msg_type_name(p.type) << " +" << extra;
    }
  }
}

TEST(Payload, RandomAndMutatedPayloadsNeverCrashAndAcceptOnlyCanonical) {
  std::mt19937 rng(31);
  const auto valid = valid_payloads();
  const MsgType types[] = {MsgType::kInfo,    MsgType::kSamples,       MsgType::kCalStage, MsgType::kCalInfo,
                           MsgType::kSetRate, MsgType::kSetOutputMode, MsgType::kAck,      MsgType::kNak};
  int accepted = 0;
  for (int trial = 0; trial < 40000; ++trial) {
    Bytes p;
    MsgType t;
    if (trial % 2 == 0) {
      t = types[rng() % std::size(types)];
      p.resize(rng() % (kMaxPayload + 1));
      for (auto& b : p) b = static_cast<std::uint8_t>(rng());
    } else {
      const auto& v = valid[rng() % valid.size()];
      t = v.type;
      p = v.payload;
      const int flips = 1 + static_cast<int>(rng() % 4);
      for (int k = 0; k < flips; ++k) p[rng() % p.size()] ^= static_cast<std::uint8_t>(1U << (rng() % 8));
    }
    auto re = parse_and_reencode(t, p);
    if (re) {
      ++accepted;
      ASSERT_EQ(*re, p) << "accepted a non-canonical " << msg_type_name(t) << " payload";
    }
  }
  EXPECT_GT(accepted, 0) << "mutations of sample values and u32 arguments are legal payloads";
}

TEST(Payload, SampleBatchLimits) {
  EXPECT_EQ(max_samples_per_batch(0), 40U);
  EXPECT_EQ(max_samples_per_batch(kSampleHasGyro), 20U);
  EXPECT_EQ(max_samples_per_batch(kSampleHasTemp), 34U);
  EXPECT_EQ(max_samples_per_batch(kSampleHasGyro | kSampleHasTemp), 18U);
  PayloadBuffer buf{};
  for (std::uint8_t flags = 0; flags < 8; ++flags) {
    SampleBatch b;
    b.flags = flags;
    b.count = static_cast<std::uint8_t>(max_samples_per_batch(flags));
    auto n = encode_samples(b, buf);
    ASSERT_TRUE(n) << int{flags};
    EXPECT_LE(*n, kMaxPayload);
    EncodedFrame frame{};
    EXPECT_TRUE(encode_frame(MsgType::kSamples, 0, std::span(buf).first(*n), frame));
    b.count = static_cast<std::uint8_t>(b.count + 1);
    EXPECT_FALSE(encode_samples(b, buf)) << int{flags};
  }
  SampleBatch empty;
  EXPECT_FALSE(encode_samples(empty, buf));
  SampleBatch bad_flags;
  bad_flags.count = 1;
  bad_flags.flags = 0x08;
  EXPECT_FALSE(encode_samples(bad_flags, buf));
}

TEST(Payload, SampleTimestampExpansion) {
  SampleBatch b;
  b.first_seq = 0xFFFFFFF0;
  b.t0_us = 5;
  b.period_ns = 333333;  // 3 kHz: t_us is floor(i·period_ns/1000), exact per sample
  b.count = 40;
  PayloadBuffer buf{};
  auto n = encode_samples(b, buf);
  ASSERT_TRUE(n);
  SampleBatch out;
  ASSERT_TRUE(parse_samples(std::span(buf).first(*n), out));
  for (std::uint32_t i = 0; i < 40; ++i) {
    EXPECT_EQ(out.samples[i].seq, 0xFFFFFFF0U + i);
    EXPECT_EQ(out.samples[i].t_us, 5U + (i * 333333ULL) / 1000U);
  }
}

TEST(Payload, InfoRejections) {
  PayloadBuffer buf{};
  DeviceInfo d = golden::info();
  Bytes good = bytes(buf, encode_info(d, buf));
  Bytes b = good;
  b[10] = 'x';  // vendor "calibd" then NULs: a byte after the NUL
  EXPECT_FALSE(parse_info(b));
  b = good;
  b[96 + 14] = 17;  // n_rates > 16
  EXPECT_FALSE(parse_info(b));
  b = good;
  b[96 + 15] = 1;  // reserved
  EXPECT_FALSE(parse_info(b));
  d.counts_per_g = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(parse_info(bytes(buf, encode_info(d, buf))));
  d.counts_per_g = 0.0F;
  EXPECT_FALSE(parse_info(bytes(buf, encode_info(d, buf))));
  d = golden::info();
  d.serial = std::string(24, 'S');  // a full-width string has no terminator and is legal
  d.rates_hz.assign(16, 100);
  auto parsed = parse_info(bytes(buf, encode_info(d, buf)));
  ASSERT_TRUE(parsed);
  EXPECT_EQ(*parsed, d);
}

TEST(Payload, InfoEncoderTruncatesToTheWireLimits) {
  PayloadBuffer buf{};
  DeviceInfo d = golden::info();
  d.vendor = std::string(30, 'V');  // char[24] on the wire
  d.rates_hz.assign(20, 400);       // at most 16 rates
  auto parsed = parse_info(bytes(buf, encode_info(d, buf)));
  ASSERT_TRUE(parsed);
  EXPECT_EQ(parsed->vendor, std::string(24, 'V'));
  EXPECT_EQ(parsed->rates_hz.size(), kMaxRates);
}

TEST(Payload, CalInfoRejections) {
  PayloadBuffer buf{};
  Bytes good = bytes(buf, encode_cal_info(golden::cal_info(), buf));
  Bytes b = good;
  b[4] = 9;  // header generation differs from the record's
  auto r = parse_cal_info(b);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kCorrupt);
  b = good;
  b[1] = 0;  // says no record, yet 136 bytes
  EXPECT_FALSE(parse_cal_info(b));
  b = good;
  b[1] = 0x03;
  EXPECT_FALSE(parse_cal_info(b));
  b = good;
  b[8 + 60] ^= 0x01;  // record CRC
  r = parse_cal_info(b);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kCorrupt);
  Bytes empty = bytes(buf, encode_cal_info(golden::cal_info_empty(), buf));
  empty[1] = 1;  // says record, but only 8 bytes
  EXPECT_FALSE(parse_cal_info(empty));
}

TEST(Payload, SmallMessageRejections) {
  const Bytes mode2 = {2};
  EXPECT_FALSE(parse_output_mode(mode2));
  const Bytes nak0 = {0x24, 9, 0, 0, 0};
  EXPECT_FALSE(parse_nak(nak0));
  const Bytes nak_future = {0xAA, 1, 0, 0x34, 0x12};  // unknown type and code from a newer device
  auto nak = parse_nak(nak_future);
  ASSERT_TRUE(nak);
  EXPECT_EQ(nak_code_name(nak->code), "unknown");
  EXPECT_EQ(msg_type_name(nak->refused_type), "UNKNOWN");
}

TEST(Payload, NamesAreStable) {
  EXPECT_EQ(msg_type_name(MsgType::kCalCommit), "CAL_COMMIT");
  EXPECT_EQ(nak_code_name(NakCode::kGenerationMismatch), "generation_mismatch");
}

}  // namespace
}  // namespace calib::proto
