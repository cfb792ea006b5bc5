// SPDX-License-Identifier: MIT
// Tells from a device's running statistics whether its samples are going elsewhere: a second
// reader on the same port (a serial monitor, another daemon that bypassed the exclusive
// open, root ignores TIOCEXCL) takes whole frames, so this reader sees the wire's sequence
// counter jump with no frame errors to explain it, or, in families without a counter
// (text-stream, WitMotion), fewer samples than the declared rate. Samples lost to a noisy
// line come with rejected frames and are not blamed on a second reader. Evaluated per
// window of kWindowS; kBadWindows in a row raise the warning (a host stalled for a moment
// loses samples once, a second reader keeps taking them), one healthy window clears it.
// Pure: the caller passes the time.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "calib/drivers/device.hpp"

namespace calib::drivers {

class StreamHealth {
 public:
  static constexpr double kWindowS = 2.0;
  static constexpr double kMissingShare = 0.2;    // of the samples the window should hold
  static constexpr double kPerRejectedFrame = 3;  // missing samples one rejected frame explains
  static constexpr std::uint64_t kMinExpected = 10;
  static constexpr int kBadWindows = 2;

  // `declared_hz`: the device's declared rate (0: unknown, only the counter is checked).
  void update(const StreamStats& stats, std::uint32_t declared_hz, double now_s);
  const std::optional<std::string>& warning() const noexcept { return warning_; }

 private:
  std::optional<std::string> judge(const StreamStats& now, std::uint32_t declared_hz, double elapsed_s) const;

  bool started_ = false;
  double window_start_s_ = 0.0;
  StreamStats base_;
  int bad_windows_ = 0;
  std::optional<std::string> warning_;
};

}  // namespace calib::drivers
