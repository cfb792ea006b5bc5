// SPDX-License-Identifier: MIT
// HID framing: packing layout, reassembly of frames spanning reports (and reports holding
// several frames) through the one stream decoder, and rejection of malformed reports.
#include "calib/proto/hid_report.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "calib/proto/wire.hpp"

namespace calib::proto {
namespace {

std::vector<std::uint8_t> frame_bytes(MsgType type, std::uint16_t seq, std::size_t payload_len, std::mt19937& rng) {
  std::vector<std::uint8_t> payload(payload_len);
  for (auto& b : payload) b = static_cast<std::uint8_t>(rng());
  EncodedFrame buf{};
  auto n = encode_frame(type, seq, payload, buf);
  EXPECT_TRUE(n);
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n)};
}

TEST(HidReport, PackLayout) {
  const std::vector<std::uint8_t> stream = {0x04, 0x01, 0x01, 0x01, 0x05, 0x76, 0xeb, 0xc1, 0x23, 0x00};
  HidReport r{};
  r.fill(0xEE);
  ASSERT_EQ(hid_pack_report(stream, r), stream.size());
  EXPECT_EQ(r[0], kHidReportId);
  EXPECT_EQ(r[1], stream.size());
  EXPECT_TRUE(std::equal(stream.begin(), stream.end(), r.begin() + 2));
  for (std::size_t i = 2 + stream.size(); i < r.size(); ++i) EXPECT_EQ(r[i], 0) << i;
  EXPECT_EQ(hid_pack_report({}, r), 0U);
}

TEST(HidReport, StreamSplitsIn62ByteChunks) {
  std::vector<std::uint8_t> stream(62 * 3 + 1, 0x5A);
  const auto reports = hid_pack_stream(stream);
  ASSERT_EQ(reports.size(), 4U);
  EXPECT_EQ(reports[0][1], 62);
  EXPECT_EQ(reports[3][1], 1);
  EXPECT_TRUE(hid_pack_stream({}).empty());
}

TEST(HidReport, ReassemblesFramesAcrossReports) {
  std::mt19937 rng(21);
  std::vector<std::uint8_t> stream;
  std::vector<std::uint16_t> seqs;
  for (std::uint16_t i = 0; i < 300; ++i) {
    const auto f = frame_bytes(MsgType::kSamples, i, rng() % (kMaxPayload + 1), rng);
    stream.insert(stream.end(), f.begin(), f.end());
    seqs.push_back(i);
  }
  FrameDecoder dec;
  std::vector<std::uint16_t> got;
  for (const auto& r : hid_pack_stream(stream)) {
    ASSERT_TRUE(hid_feed_report(r, dec, [&](const FrameView& f) { got.push_back(f.header.seq); }));
  }
  EXPECT_EQ(got, seqs);
  EXPECT_EQ(dec.stats().frames_rejected, 0U);
}

TEST(HidReport, RejectsMalformedReports) {
  HidReport good{};
  const std::vector<std::uint8_t> data = {1, 2, 3};
  hid_pack_report(data, good);
  ASSERT_TRUE(hid_unpack_report(good));
  EXPECT_EQ(hid_unpack_report(good)->size(), 3U);

  HidReport r = good;
  r[0] = 0x02;
  EXPECT_FALSE(hid_unpack_report(r));
  r = good;
  r[1] = 0;
  EXPECT_FALSE(hid_unpack_report(r));
  r = good;
  r[1] = 63;
  EXPECT_FALSE(hid_unpack_report(r));
  r = good;
  r[1] = 255;
  EXPECT_FALSE(hid_unpack_report(r));
  r = good;
  r[63] = 0x01;  // padding must be zero
  EXPECT_FALSE(hid_unpack_report(r));
  EXPECT_FALSE(hid_unpack_report(std::span(good).first(63)));
  EXPECT_FALSE(hid_unpack_report({}));
  r = good;
  r[1] = 62;  // full length: the zeros become data, which is legal
  EXPECT_TRUE(hid_unpack_report(r));
}

TEST(HidReport, BadReportDropsOnlyTheTornFrame) {
  std::mt19937 rng(22);
  std::vector<std::uint8_t> stream;
  for (std::uint16_t i = 0; i < 3; ++i) {
    const auto f = frame_bytes(MsgType::kSamples, i, 150, rng);  // ~3 reports each
    stream.insert(stream.end(), f.begin(), f.end());
  }
  auto reports = hid_pack_stream(stream);
  reports[4][1] = 200;  // corrupt length in a report inside frame 1
  FrameDecoder dec;
  std::vector<std::uint16_t> got;
  int errors = 0;
  for (const auto& r : reports) {
    if (!hid_feed_report(r, dec, [&](const FrameView& f) { got.push_back(f.header.seq); })) ++errors;
  }
  EXPECT_EQ(errors, 1);
  EXPECT_EQ(got, (std::vector<std::uint16_t>{0, 2}));
}

}  // namespace
}  // namespace calib::proto
