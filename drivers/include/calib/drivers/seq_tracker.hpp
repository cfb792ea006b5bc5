// SPDX-License-Identifier: MIT
// Counts samples missing from a stream according to its 32-bit wire sequence numbers.
// Problem: the ring can only see its own overruns; loss upstream (a dropped frame, a
// rejected CRC, a device-side FIFO overflow) shows only as a jump in seq. Survives: wrap
// at 2^32 (unsigned distance), a backwards jump (device reboot or stream restart: counted
// as a resync, not as ~4e9 missing samples), duplicates (ignored).
#pragma once

#include <cstdint>

namespace calib::drivers {

class SeqTracker {
 public:
  // Records one sample's seq; returns how many samples were skipped before it.
  std::uint64_t observe(std::uint32_t seq) noexcept {
    if (!started_) {
      started_ = true;
      next_ = seq + 1;
      return 0;
    }
    const std::uint32_t ahead = seq - next_;  // modulo 2^32
    if (ahead == 0) {
      next_ = seq + 1;
      return 0;
    }
    if (ahead < kMaxForwardJump) {
      gaps_ += ahead;
      next_ = seq + 1;
      return ahead;
    }
    if (static_cast<std::uint32_t>(next_ - 1 - seq) < kMaxForwardJump &&
        static_cast<std::uint32_t>(next_ - seq) <= kDuplicateWindow) {
      ++duplicates_;  // a repeat of something recent
      return 0;
    }
    ++resyncs_;
    next_ = seq + 1;
    return 0;
  }
  // Next observe() starts a fresh run (after stream stop/start).
  void reset() noexcept { started_ = false; }

  std::uint64_t gaps() const noexcept { return gaps_; }
  std::uint64_t resyncs() const noexcept { return resyncs_; }
  std::uint64_t duplicates() const noexcept { return duplicates_; }

 private:
  static constexpr std::uint32_t kMaxForwardJump = 1U << 31;
  static constexpr std::uint32_t kDuplicateWindow = 64;  // about one batch
  bool started_ = false;
  std::uint32_t next_ = 0;
  std::uint64_t gaps_ = 0;
  std::uint64_t resyncs_ = 0;
  std::uint64_t duplicates_ = 0;
};

}  // namespace calib::drivers
