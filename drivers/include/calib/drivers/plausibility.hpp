// SPDX-License-Identifier: MIT
// Plausibility limits on what a device declares and sends, applied by every family at the
// driver boundary (docs/drivers.md §device data limits).
//
// Problem: a broken or hostile device can declare a rate of 4294967295 Hz or a sensitivity of
// 1e-30 counts/g (a session then waits silently forever), send readings far beyond its own
// full range (2^31 counts, which would be averaged into a "still" pose), or stream at many
// times its declared rate. The limits:
//  * attach: a declared rate (current or selectable) outside [1 Hz, 100 kHz] or a sensitivity
//    outside [0.1, 1e7] counts/g, or a full range that does not fit the int32 sample, is
//    refused with an error naming the value and the limit (0 = "unknown" stays allowed);
//  * samples: an accelerometer reading beyond kRangeMargin × the declared full range (raw
//    counts, or µm/s² for calibrated output) is dropped before the ring and counted;
//  * rate: a device that delivers ≥ 2× its declared rate in two consecutive 1 s windows of the
//    host's monotonic clock (one window could be a stalled reader's backlog) is flagged with a
//    warning; its samples still flow (the solver uses time stamps, not rates).
#pragma once

#include <cstdint>
#include <string>

#include "calib/drivers/device.hpp"
#include "calib/drivers/sample.hpp"
#include "calib/result.hpp"

namespace calib::drivers {

inline constexpr double kMinRateHz = 1.0;
inline constexpr double kMaxRateHz = 100000.0;
inline constexpr double kMinCountsPerG = 0.1;
inline constexpr double kMaxCountsPerG = 1e7;
inline constexpr double kRangeMargin = 1.25;  // nominal sensitivity may be off by a few %
inline constexpr double kRateExcessFactor = 2.0;

// kProtocol naming the implausible declaration, or success.
Result<void> check_capabilities(const Capabilities& caps);

// The largest plausible |accel| component of a sample with these flags (0 = no limit, the
// device declares no range or sensitivity).
double accel_limit(const Capabilities& caps, std::uint8_t sample_flags);
bool sample_plausible(const Sample& s, const Capabilities& caps);

// Counts samples per 1 s window of the host's monotonic clock against the declared rate.
class RateMonitor {
 public:
  // `n` samples arrived at `now_us` (monotonic). Returns true when a window just closed with
  // ≥ kRateExcessFactor × declared_hz samples, as did the one before (declared_hz 0: never).
  bool observe(std::uint64_t n, std::uint64_t now_us, std::uint32_t declared_hz);
  std::uint64_t excess_windows() const noexcept { return excess_windows_; }
  double last_excess_hz() const noexcept { return last_excess_hz_; }

 private:
  std::uint64_t window_start_us_ = 0;
  std::uint64_t count_ = 0;
  std::uint64_t excess_windows_ = 0;
  double last_excess_hz_ = 0.0;
  bool previous_fast_ = false;
};

}  // namespace calib::drivers
