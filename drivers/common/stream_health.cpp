// SPDX-License-Identifier: MIT
// Samples going elsewhere, from the sequence counter or the rate (see stream_health.hpp).
#include "calib/drivers/stream_health.hpp"

#include <cstdio>
#include <utility>

namespace calib::drivers {

void StreamHealth::update(const StreamStats& stats, std::uint32_t declared_hz, double now_s) {
  if (!started_ || stats.samples_received < base_.samples_received) {  // first call, or a new stream
    started_ = true;
    window_start_s_ = now_s;
    base_ = stats;
    return;
  }
  const double elapsed = now_s - window_start_s_;
  if (elapsed < kWindowS) return;
  auto bad = judge(stats, declared_hz, elapsed);
  bad_windows_ = bad ? bad_windows_ + 1 : 0;
  if (!bad) {
    warning_.reset();
  } else if (bad_windows_ >= kBadWindows) {
    warning_ = std::move(bad);
  }
  window_start_s_ = now_s;
  base_ = stats;
}

std::optional<std::string> StreamHealth::judge(const StreamStats& now, std::uint32_t declared_hz,
                                               double elapsed_s) const {
  const std::uint64_t received = now.samples_received - base_.samples_received;
  const std::uint64_t gaps = now.sequence_gaps - base_.sequence_gaps;
  const std::uint64_t rejected = now.frames_rejected - base_.frames_rejected;
  const double explained = kPerRejectedFrame * static_cast<double>(rejected);
  char buf[320];
  // The wire's counter: samples missing between the ones received.
  const double counted = static_cast<double>(received + gaps);
  if (received + gaps >= kMinExpected && static_cast<double>(gaps) >= kMissingShare * counted &&
      static_cast<double>(gaps) > explained) {
    std::snprintf(buf, sizeof buf,
                  "samples are going elsewhere: the sequence counter skipped %llu of %llu samples in %.0f s with %llu "
                  "rejected frame(s); another reader on the port? (a serial monitor, a second daemon)",
                  static_cast<unsigned long long>(gaps), static_cast<unsigned long long>(received + gaps), elapsed_s,
                  static_cast<unsigned long long>(rejected));
    return std::string(buf);
  }
  // No counter on the wire (or none skipped): the rate against the declared one.
  if (declared_hz == 0) return std::nullopt;
  const double expected = declared_hz * elapsed_s;
  const double missing = expected - static_cast<double>(received + gaps);
  if (expected >= static_cast<double>(kMinExpected) && missing >= kMissingShare * expected && missing > explained) {
    std::snprintf(buf, sizeof buf,
                  "samples are going elsewhere: %.1f Hz received of the declared %u Hz over %.0f s with %llu rejected "
                  "frame(s); another reader on the port? (a serial monitor, a second daemon)",
                  static_cast<double>(received) / elapsed_s, declared_hz, elapsed_s,
                  static_cast<unsigned long long>(rejected));
    return std::string(buf);
  }
  return std::nullopt;
}

}  // namespace calib::drivers
