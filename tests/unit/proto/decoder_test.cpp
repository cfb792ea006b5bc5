// SPDX-License-Identifier: MIT
// Streaming frame decoder: identical results whether fed whole, byte by byte or in random
// chunks; oversize runs, short frames, wrong versions and torn frames are rejected and
// counted, and the decoder resynchronises on the next delimiter.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "calib/proto/cobs.hpp"
#include "calib/proto/wire.hpp"
#include "frame_gen.hpp"

namespace calib::proto {
namespace {

using testing::GenFrame;

struct Got {
  MsgType type;
  std::uint16_t seq;
  std::vector<std::uint8_t> payload;
  bool operator==(const Got&) const = default;
};

std::vector<Got> expected_of(const std::vector<GenFrame>& frames) {
  std::vector<Got> out;
  for (const auto& f : frames) out.push_back({f.type, f.seq, f.payload});
  return out;
}

auto collector(std::vector<Got>& out) {
  return [&out](const FrameView& f) {
    out.push_back({f.header.type, f.header.seq, {f.payload.begin(), f.payload.end()}});
  };
}

std::vector<std::uint8_t> concat(const std::vector<GenFrame>& frames) {
  std::vector<std::uint8_t> s;
  for (const auto& f : frames) s.insert(s.end(), f.encoded.begin(), f.encoded.end());
  return s;
}

// COBS-encodes arbitrary decoded bytes (header, payload and CRC chosen by the caller).
std::vector<std::uint8_t> raw_frame(const std::vector<std::uint8_t>& decoded) {
  std::vector<std::uint8_t> out(cobs_max_encoded_size(decoded.size()) + 1);
  const std::size_t n = cobs_encode(decoded, out).value();
  out.resize(n);
  out.push_back(0);
  return out;
}

std::vector<std::uint8_t> with_crc(std::vector<std::uint8_t> body) {
  const std::uint32_t crc = cal_crc32c(0, body.data(), body.size());
  for (int i = 0; i < 4; ++i) body.push_back(static_cast<std::uint8_t>(crc >> (8 * i)));
  return body;
}

class DecoderTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::mt19937_64 rng(41);
    for (std::uint16_t i = 0; i < 2000; ++i) frames_.push_back(testing::make_random_frame(rng, i));
    stream_ = concat(frames_);
  }
  std::vector<GenFrame> frames_;
  std::vector<std::uint8_t> stream_;
};

TEST_F(DecoderTest, WholeBufferYieldsEveryFrame) {
  FrameDecoder dec;
  std::vector<Got> got;
  dec.feed(stream_, collector(got));
  EXPECT_EQ(got, expected_of(frames_));
  EXPECT_EQ(dec.stats().frames_ok, frames_.size());
  EXPECT_EQ(dec.stats().frames_rejected, 0U);
  EXPECT_EQ(dec.stats().bytes_discarded, 0U);
}

TEST_F(DecoderTest, ByteByByteEqualsWhole) {
  FrameDecoder dec;
  std::vector<Got> got;
  for (std::size_t i = 0; i < stream_.size(); ++i) dec.feed(std::span(stream_).subspan(i, 1), collector(got));
  EXPECT_EQ(got, expected_of(frames_));
}

TEST_F(DecoderTest, RandomChunksEqualWhole) {
  std::mt19937 rng(42);
  for (int round = 0; round < 5; ++round) {
    FrameDecoder dec;
    std::vector<Got> got;
    std::size_t pos = 0;
    while (pos < stream_.size()) {
      const std::size_t n = std::min<std::size_t>(stream_.size() - pos, rng() % 700);  // includes empty reads
      dec.feed(std::span(stream_).subspan(pos, n), collector(got));
      pos += n;
    }
    EXPECT_EQ(got, expected_of(frames_)) << "round " << round;
  }
}

// Payloads from all zeros to no zeros at all exercise both in-place COBS paths of the
// decoder (plain blocks, and 0xFF blocks of 254-byte runs).
TEST_F(DecoderTest, PayloadsOfEveryZeroDensityRoundTrip) {
  std::mt19937 rng(43);
  std::vector<GenFrame> frames;
  for (std::uint16_t i = 0; i < 3000; ++i) {
    std::vector<std::uint8_t> payload(rng() % (kMaxPayload + 1));
    const unsigned zero_odds = i % 3 == 0 ? 0 : 1 + rng() % 300;  // 0: no zeros
    for (auto& b : payload) {
      b = (zero_odds != 0 && rng() % zero_odds == 0) ? 0 : static_cast<std::uint8_t>(1 + rng() % 255);
    }
    EncodedFrame buf{};
    const std::size_t n = encode_frame(MsgType::kSamples, i, payload, buf).value();
    frames.push_back({MsgType::kSamples, i, payload, {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)}});
  }
  FrameDecoder dec;
  std::vector<Got> got;
  dec.feed(concat(frames), collector(got));
  EXPECT_EQ(got, expected_of(frames));
  EXPECT_EQ(dec.stats().frames_rejected, 0U);
}

TEST_F(DecoderTest, LargestFrameIsAccepted) {
  std::vector<std::uint8_t> payload(kMaxPayload, 0x7F);
  EncodedFrame buf{};
  auto n = encode_frame(MsgType::kSamples, 1, payload, buf);
  ASSERT_TRUE(n);
  EXPECT_LE(*n, kMaxEncodedFrame);
  FrameDecoder dec;
  std::vector<Got> got;
  dec.feed(std::span(buf).first(*n), collector(got));
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].payload, payload);
  std::vector<std::uint8_t> too_long(kMaxPayload + 1);
  EXPECT_FALSE(encode_frame(MsgType::kSamples, 1, too_long, buf));
  EXPECT_FALSE(encode_frame(MsgType::kSamples, 1, payload, std::span(buf).first(*n - 1)));
}

TEST_F(DecoderTest, OversizeRunIsRejectedAndDecoderRecovers) {
  for (std::size_t run : {512U, 513U, 1000U, 100000U}) {
    FrameDecoder dec;
    std::vector<Got> got;
    std::vector<std::uint8_t> s(run, 0x42);
    s.push_back(0);
    s.insert(s.end(), frames_[0].encoded.begin(), frames_[0].encoded.end());
    dec.feed(s, collector(got));
    EXPECT_EQ(dec.stats().oversize, 1U) << run;
    EXPECT_EQ(dec.stats().bytes_discarded, run);
    ASSERT_EQ(got.size(), 1U) << run;
    EXPECT_EQ(got[0].seq, frames_[0].seq);
  }
  FrameDecoder dec;  // 511 bytes is within the limit: rejected by COBS/CRC, not as oversize
  std::vector<std::uint8_t> s(511, 0x42);
  s.push_back(0);
  dec.feed(s, [](const FrameView&) { ADD_FAILURE(); });
  EXPECT_EQ(dec.stats().oversize, 0U);
  EXPECT_EQ(dec.stats().frames_rejected, 1U);
}

TEST_F(DecoderTest, RejectsShortFramesWrongVersionAndBadCrc) {
  FrameDecoder dec;
  std::vector<Got> got;
  const std::vector<std::uint8_t> good_body = {kProtocolVersion, 0x01, 0x07, 0x00};
  dec.feed(raw_frame(with_crc(good_body)), collector(got));
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].seq, 7);

  std::vector<std::uint8_t> v2 = good_body;
  v2[0] = 2;
  dec.feed(raw_frame(with_crc(v2)), collector(got));  // valid CRC, unknown version
  auto bad_crc = with_crc(good_body);
  bad_crc.back() ^= 0x80;
  dec.feed(raw_frame(bad_crc), collector(got));
  const std::vector<std::uint8_t> short_frame = {0x01, 0x01, 0x00};
  dec.feed(raw_frame(with_crc(short_frame)),
           collector(got));                                         // 7 decoded bytes: no room for a header
  const std::vector<std::uint8_t> torn = {0x09, 0x11, 0x22, 0x00};  // code points past the end
  dec.feed(torn, collector(got));
  EXPECT_EQ(got.size(), 1U);
  EXPECT_EQ(dec.stats().frames_ok, 1U);
  EXPECT_EQ(dec.stats().frames_rejected, 4U);
}

TEST_F(DecoderTest, IdleDelimitersAreNotErrors) {
  FrameDecoder dec;
  std::vector<std::uint8_t> s(100, 0);
  s.insert(s.end(), frames_[1].encoded.begin(), frames_[1].encoded.end());
  s.insert(s.end(), 10, 0);
  std::vector<Got> got;
  dec.feed(s, collector(got));
  EXPECT_EQ(got.size(), 1U);
  EXPECT_EQ(dec.stats().frames_rejected, 0U);
  EXPECT_EQ(dec.stats().bytes_discarded, 0U);
}

TEST_F(DecoderTest, ResetDropsAPartialFrame) {
  FrameDecoder dec;
  std::vector<Got> got;
  const auto& f = frames_[2].encoded;
  dec.feed(std::span(f).first(f.size() / 2), collector(got));
  dec.reset();
  dec.feed(frames_[3].encoded, collector(got));
  ASSERT_EQ(got.size(), 1U);
  EXPECT_EQ(got[0].seq, frames_[3].seq);
}

}  // namespace
}  // namespace calib::proto
