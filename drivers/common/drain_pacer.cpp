// SPDX-License-Identifier: MIT
// Implements the pause rule of drain_pacer.hpp.
#include "common/drain_pacer.hpp"

#include <algorithm>

namespace calib::drivers {

std::uint64_t DrainPacer::after_drain(std::size_t bytes, std::uint64_t now_us, bool busy_allowed) {
  const std::uint64_t cycle_us = have_last_ && now_us > last_us_ ? now_us - last_us_ : 0;
  last_us_ = now_us;
  have_last_ = true;
  // No rate yet (first drain, or a clock that did not move), nothing read, or bytes / cycle
  // below the busy rate (a quiet line): poll at once, as without pacing.
  if (!busy_allowed || cycle_us == 0 || bytes == 0) return 0;
  if (bytes * 1'000'000 < kBusyBytesPerSecond * cycle_us) return 0;
  // p = kBudgetBytes / r with r = bytes / cycle_us.
  const std::uint64_t pause_us = static_cast<std::uint64_t>(kBudgetBytes) * cycle_us / bytes;
  return std::min(pause_us, kMaxPauseUs);
}

}  // namespace calib::drivers
