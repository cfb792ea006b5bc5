// SPDX-License-Identifier: MIT
// Byte-stream fault injection (see faults.hpp).
#include "faults.hpp"

namespace calib::mock {

void FaultInjector::apply(std::span<const std::uint8_t> frame, std::vector<std::uint8_t>& out) {
  if (chance(config_.drop_rate)) {
    ++counters_.dropped_frames;
    return;
  }
  if (chance(config_.garbage_rate)) {
    ++counters_.garbage_bursts;
    const auto len = 1 + rng_() % 64;
    for (std::uint64_t i = 0; i < len; ++i) out.push_back(static_cast<std::uint8_t>(rng_()));
    counters_.garbage_bytes += len;
  }
  for (std::uint8_t b : frame) {
    if (chance(config_.corrupt_rate)) {
      b = static_cast<std::uint8_t>(b ^ (1u << (rng_() % 8)));
      ++counters_.corrupted_bytes;
    }
    out.push_back(b);
  }
}

}  // namespace calib::mock
