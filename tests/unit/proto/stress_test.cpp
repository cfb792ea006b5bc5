// SPDX-License-Identifier: MIT
// Decoder stress properties from the issue (item 6):
//  * garbage spliced between 10⁵ frames — random bursts with and without 0x00, truncated
//    frames, runs longer than a frame — and the stream fed in random chunks: every intact
//    frame is recovered, in order, and no frame is invented;
//  * ≥ 10⁶ realistic sample-batch frames with 1–5 flipped bits: none is accepted.
// A frame counts as intact when its bytes are unmodified and a 0x00 (or the stream start)
// precedes it; a burst not ending in 0x00 legitimately tears the frame after it.
#include <gtest/gtest.h>

#include <random>
#include <vector>

#include "calib/proto/wire.hpp"
#include "frame_gen.hpp"

namespace calib::proto {
namespace {

using testing::GenFrame;

TEST(DecoderStress, GarbageSplicedBetween100kFrames) {
  constexpr std::size_t kFrames = 100000;
  std::mt19937_64 rng(51);
  std::vector<GenFrame> frames;
  frames.reserve(kFrames);
  for (std::size_t i = 0; i < kFrames; ++i)
    frames.push_back(testing::make_random_frame(rng, static_cast<std::uint16_t>(i)));

  std::vector<std::uint8_t> stream;
  std::vector<std::size_t> intact;  // indices of frames that must come out
  bool clean = true;                // the last byte appended was a delimiter (or start)
  std::size_t bursts = 0;
  for (std::size_t i = 0; i < kFrames; ++i) {
    if (rng() % 4 == 0) {  // a garbage burst before this frame
      ++bursts;
      switch (rng() % 5) {
        case 0:  // random bytes, zeros included
        case 1: {
          const std::size_t n = 1 + rng() % 300;
          for (std::size_t k = 0; k < n; ++k) stream.push_back(static_cast<std::uint8_t>(rng()));
          break;
        }
        case 2: {  // a truncated frame (hotplug in the middle of a frame): at least its last
                   // data byte is missing, so even with a 0x00 after it it is not a frame
          const auto& other = frames[rng() % kFrames].encoded;
          const std::size_t cut = 1 + rng() % (other.size() - 2);
          stream.insert(stream.end(), other.begin(), other.begin() + static_cast<std::ptrdiff_t>(cut));
          break;
        }
        case 3: {  // a frame's tail (decoder started in the middle of a frame)
          const auto& other = frames[rng() % kFrames].encoded;
          const std::size_t cut = 1 + rng() % (other.size() - 1);
          stream.insert(stream.end(), other.begin() + static_cast<std::ptrdiff_t>(cut), other.end());
          break;
        }
        default: {  // a run without zeros, longer than any frame (wrong baud rate)
          const std::size_t n = 400 + rng() % 800;
          for (std::size_t k = 0; k < n; ++k) stream.push_back(static_cast<std::uint8_t>(1 + rng() % 255));
          break;
        }
      }
      if (rng() % 10 < 7) stream.push_back(0);  // most bursts end on a delimiter
      clean = stream.back() == 0;
    }
    if (clean) intact.push_back(i);
    stream.insert(stream.end(), frames[i].encoded.begin(), frames[i].encoded.end());
    clean = true;
  }

  FrameDecoder dec;
  std::size_t next = 0;  // position in `intact`
  std::size_t invented = 0;
  std::size_t out_of_order = 0;
  std::size_t got = 0;
  auto sink = [&](const FrameView& f) {
    ++got;
    // Frames come out in stream order: skip intact frames only if they were lost.
    while (next < intact.size()) {
      const GenFrame& want = frames[intact[next]];
      if (want.seq == f.header.seq && want.type == f.header.type &&
          std::equal(f.payload.begin(), f.payload.end(), want.payload.begin(), want.payload.end())) {
        ++next;
        return;
      }
      ++out_of_order;  // an intact frame was skipped
      ++next;
    }
    ++invented;
  };
  std::size_t pos = 0;
  while (pos < stream.size()) {
    const std::size_t n = std::min<std::size_t>(stream.size() - pos, 1 + rng() % 2048);
    dec.feed(std::span(stream).subspan(pos, n), sink);
    pos += n;
  }
  EXPECT_GT(bursts, kFrames / 5);
  EXPECT_EQ(invented, 0U);
  EXPECT_EQ(out_of_order, 0U) << "intact frames lost";
  EXPECT_EQ(next, intact.size());
  EXPECT_EQ(got, intact.size());
  EXPECT_EQ(dec.stats().frames_ok, intact.size());
  EXPECT_GT(dec.stats().oversize, 0U);
  EXPECT_GT(intact.size(), kFrames * 9 / 10);
  std::printf(
      "frames %zu, bursts %zu, intact %zu, recovered %zu, rejected runs %llu, oversize %llu, "
      "discarded bytes %llu\n",
      kFrames, bursts, intact.size(), got, static_cast<unsigned long long>(dec.stats().frames_rejected),
      static_cast<unsigned long long>(dec.stats().oversize),
      static_cast<unsigned long long>(dec.stats().bytes_discarded));
}

TEST(DecoderStress, MillionFramesWithFlippedBitsNoneAccepted) {
  constexpr std::size_t kTrials = 1000000;
  std::mt19937_64 rng(61);
  // Realistic streaming frames: full and partial accel batches, some with gyro/temp.
  std::vector<GenFrame> bases;
  for (std::uint16_t i = 0; i < 64; ++i) {
    const std::uint8_t flags = static_cast<std::uint8_t>(i % 4);
    const std::size_t count = i % 3 == 0 ? max_samples_per_batch(flags) : 1 + rng() % max_samples_per_batch(flags);
    bases.push_back(testing::make_samples_frame(rng, i, static_cast<std::uint32_t>(rng()), flags, count));
  }
  FrameDecoder dec;
  std::size_t accepted = 0;
  std::size_t accepted_different = 0;
  std::size_t bytes = 0;
  std::vector<std::uint8_t> buf;
  for (std::size_t t = 0; t < kTrials; ++t) {
    const GenFrame& base = bases[t % bases.size()];
    buf = base.encoded;
    const std::size_t body = buf.size() - 1;  // flip bits in the frame, keep its delimiter
    const int flips = 1 + static_cast<int>(t % 5);
    std::size_t positions[5];
    for (int k = 0; k < flips; ++k) {
      bool fresh;
      do {  // distinct bit positions, so flips never cancel out
        positions[k] = rng() % (body * 8);
        fresh = true;
        for (int j = 0; j < k; ++j) fresh = fresh && positions[j] != positions[k];
      } while (!fresh);
      buf[positions[k] / 8] ^= static_cast<std::uint8_t>(1U << (positions[k] % 8));
    }
    dec.reset();
    dec.feed(buf, [&](const FrameView& f) {
      ++accepted;
      if (f.header.seq != base.seq || f.header.type != base.type ||
          !std::equal(f.payload.begin(), f.payload.end(), base.payload.begin(), base.payload.end())) {
        ++accepted_different;
      }
    });
    bytes += buf.size();
  }
  std::printf("trials %zu, bytes %zu, accepted %zu, accepted-but-different %zu, rejected runs %llu\n", kTrials, bytes,
              accepted, accepted_different, static_cast<unsigned long long>(dec.stats().frames_rejected));
  EXPECT_EQ(accepted_different, 0U);
  EXPECT_EQ(accepted, 0U);
  EXPECT_GE(dec.stats().frames_rejected, kTrials);
}

}  // namespace
}  // namespace calib::proto
