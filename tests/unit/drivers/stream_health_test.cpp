// SPDX-License-Identifier: MIT
// StreamHealth on synthetic statistics (the time is passed in): a counter that skips samples
// with no frame errors, or a rate far below the declared one, is "going elsewhere"; losses
// explained by rejected frames (a noisy line), one bad window (a stalled host) and a healthy
// stream are not; the warning clears after a healthy window.
#include "calib/drivers/stream_health.hpp"

#include <gtest/gtest.h>

namespace calib::drivers {
namespace {

StreamStats stats(std::uint64_t received, std::uint64_t gaps, std::uint64_t rejected) {
  StreamStats s;
  s.samples_received = received;
  s.sequence_gaps = gaps;
  s.frames_rejected = rejected;
  return s;
}

TEST(StreamHealth, HealthyStreamHasNoWarning) {
  StreamHealth h;
  h.update(stats(0, 0, 0), 100, 0.0);
  h.update(stats(200, 0, 0), 100, 2.0);
  EXPECT_FALSE(h.warning());
  h.update(stats(395, 1, 0), 100, 4.0);  // one lost sample is not a second reader
  EXPECT_FALSE(h.warning());
}

TEST(StreamHealth, CounterSkipsWithoutFrameErrorsIsASecondReader) {
  StreamHealth h;
  h.update(stats(0, 0, 0), 100, 0.0);
  h.update(stats(60, 0, 0), 100, 1.0);  // within the window: not judged yet
  EXPECT_FALSE(h.warning());
  h.update(stats(105, 95, 2), 100, 2.0);
  EXPECT_FALSE(h.warning());  // one bad window: a host stall looks the same
  h.update(stats(210, 190, 2), 100, 4.0);
  ASSERT_TRUE(h.warning());
  EXPECT_NE(h.warning()->find("skipped 95 of 200"), std::string::npos) << *h.warning();
  h.update(stats(410, 190, 2), 100, 6.0);  // the other reader is gone
  EXPECT_FALSE(h.warning());
}

TEST(StreamHealth, LossesWithRejectedFramesAreANoisyLine) {
  StreamHealth h;
  h.update(stats(0, 0, 0), 100, 0.0);
  h.update(stats(150, 50, 40), 100, 2.0);
  h.update(stats(300, 100, 80), 100, 4.0);
  EXPECT_FALSE(h.warning());
}

TEST(StreamHealth, RateFarBelowTheDeclaredOneWithoutACounter) {
  StreamHealth h;
  h.update(stats(0, 0, 0), 10, 0.0);
  h.update(stats(9, 0, 0), 10, 2.0);  // 4.5 Hz of 10
  h.update(stats(18, 0, 0), 10, 4.0);
  ASSERT_TRUE(h.warning());
  EXPECT_NE(h.warning()->find("4.5 Hz received of the declared 10 Hz"), std::string::npos) << *h.warning();
  StreamHealth unknown_rate;
  unknown_rate.update(stats(0, 0, 0), 0, 0.0);
  unknown_rate.update(stats(9, 0, 0), 0, 2.0);
  unknown_rate.update(stats(18, 0, 0), 0, 4.0);
  EXPECT_FALSE(unknown_rate.warning());
}

TEST(StreamHealth, ANewStreamStartsAFreshWindow) {
  StreamHealth h;
  h.update(stats(500, 0, 0), 100, 0.0);
  h.update(stats(10, 0, 0), 100, 2.0);  // counters restarted (a reopened device)
  EXPECT_FALSE(h.warning());
  h.update(stats(210, 0, 0), 100, 4.0);
  EXPECT_FALSE(h.warning());
}

}  // namespace
}  // namespace calib::drivers
