// SPDX-License-Identifier: MIT
// Device data limits (see plausibility.hpp).
#include "calib/drivers/plausibility.hpp"

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>

namespace calib::drivers {
namespace {

constexpr double kMicroMps2PerG = 9.80665e6;
constexpr std::uint64_t kWindowUs = 1'000'000;

std::string format_number(double v) {
  char buf[48];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

bool rate_ok(std::uint32_t hz) {
  return hz == 0 || (hz >= kMinRateHz && hz <= kMaxRateHz);
}

}  // namespace

Result<void> check_capabilities(const Capabilities& caps) {
  const std::string limits = " (plausible: 1 Hz .. 100 kHz)";
  if (!rate_ok(caps.rate_hz)) {
    return fail(ErrorCode::kProtocol,
                "refused: the device declares a rate of " + std::to_string(caps.rate_hz) + " Hz" + limits);
  }
  for (std::uint32_t hz : caps.rates_hz) {
    if (!rate_ok(hz)) {
      return fail(ErrorCode::kProtocol,
                  "refused: the device declares a selectable rate of " + std::to_string(hz) + " Hz" + limits);
    }
  }
  const double s = caps.counts_per_g;
  if (s != 0.0 && !(std::isfinite(s) && s >= kMinCountsPerG && s <= kMaxCountsPerG)) {
    return fail(ErrorCode::kProtocol, "refused: the device declares a sensitivity of " + format_number(s) +
                                          " counts/g (plausible: 0.1 .. 1e7)");
  }
  if (s != 0.0 && caps.range_g > 0 &&
      s * caps.range_g > static_cast<double>(std::numeric_limits<std::int32_t>::max())) {
    return fail(ErrorCode::kProtocol, "refused: a full range of ±" + std::to_string(caps.range_g) + " g at " +
                                          format_number(s) + " counts/g does not fit a 32-bit sample");
  }
  return {};
}

double accel_limit(const Capabilities& caps, std::uint8_t sample_flags) {
  if (caps.range_g == 0) return 0.0;
  if ((sample_flags & kSampleCalibrated) != 0) return kRangeMargin * caps.range_g * kMicroMps2PerG;
  if (!(caps.counts_per_g > 0.0)) return 0.0;
  return kRangeMargin * caps.range_g * caps.counts_per_g;
}

bool sample_plausible(const Sample& s, const Capabilities& caps) {
  const double limit = accel_limit(caps, s.flags);
  if (limit <= 0.0) return true;
  for (std::int32_t v : s.accel) {
    if (std::fabs(static_cast<double>(v)) > limit) return false;
  }
  return true;
}

bool RateMonitor::observe(std::uint64_t n, std::uint64_t now_us, std::uint32_t declared_hz) {
  if (window_start_us_ == 0 || now_us < window_start_us_) {
    window_start_us_ = now_us;
    count_ = 0;
  }
  bool excess = false;
  if (now_us - window_start_us_ >= kWindowUs) {
    const double seconds = static_cast<double>(now_us - window_start_us_) * 1e-6;
    const double hz = static_cast<double>(count_) / seconds;
    const bool fast = declared_hz > 0 && hz >= kRateExcessFactor * declared_hz;
    // Two windows in a row: a reader stalled under load catches up on its backlog within one
    // window, which must not read as a fast device.
    if (fast && previous_fast_) {
      ++excess_windows_;
      last_excess_hz_ = hz;
      excess = true;
    }
    previous_fast_ = fast;
    window_start_us_ = now_us;
    count_ = 0;
  }
  count_ += n;
  return excess;
}

}  // namespace calib::drivers
