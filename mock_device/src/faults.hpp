// SPDX-License-Identifier: MIT
// Fault injection on the device→host byte stream, per encoded frame: drop the frame
// (--drop-rate, per frame), insert a burst of random garbage before it (--garbage-rate,
// per frame, 1–64 bytes that may contain 0x00 delimiters), and flip one random bit in
// individual bytes (--corrupt-rate, per byte). Seeded, so a run is reproducible.
#pragma once

#include <cstdint>
#include <random>
#include <span>
#include <vector>

namespace calib::mock {

struct FaultConfig {
  double corrupt_rate = 0.0;
  double garbage_rate = 0.0;
  double drop_rate = 0.0;
};

struct FaultCounters {
  std::uint64_t corrupted_bytes = 0;
  std::uint64_t garbage_bursts = 0;
  std::uint64_t garbage_bytes = 0;
  std::uint64_t dropped_frames = 0;
};

class FaultInjector {
 public:
  FaultInjector(FaultConfig config, std::uint64_t seed) : config_(config), rng_(seed) {}
  bool active() const noexcept { return config_.corrupt_rate > 0 || config_.garbage_rate > 0 || config_.drop_rate > 0; }
  // Appends `frame` (one encoded frame incl. delimiter) to out, with faults applied.
  void apply(std::span<const std::uint8_t> frame, std::vector<std::uint8_t>& out);
  const FaultCounters& counters() const noexcept { return counters_; }

 private:
  bool chance(double p) { return p > 0.0 && uniform_(rng_) < p; }
  FaultConfig config_;
  std::mt19937_64 rng_;
  std::uniform_real_distribution<double> uniform_{0.0, 1.0};
  FaultCounters counters_;
};

}  // namespace calib::mock
