// SPDX-License-Identifier: MIT
// How long a reader thread sleeps between two drains of a busy stream. Problem: at 8 kHz a
// device writes a wire frame every 4 ms, and waking for each one (poll, read, decode a few
// samples) is most of the ingest cost of 16 devices. Sleeping between drains lets the kernel
// gather several frames for one read, but the sleep must stay short enough that the tty
// never overflows and replies stay prompt.
//
// The rule: from the bytes of the last drain and the time since the drain before it, the
// stream's byte rate r; when r is at least kBusyBytesPerSecond, sleep p = kBudgetBytes / r,
// at most kMaxPauseUs. In a steady stream the next drain then finds about kBudgetBytes
// (half of N_TTY's 4096-byte read buffer, the smallest kernel buffer on the path); a quiet
// line (command replies, low rates) is never paused. A stream that suddenly runs k times
// faster fills k × kBudgetBytes in one pause before the next pause shrinks by k.
#pragma once

#include <cstddef>
#include <cstdint>

namespace calib::drivers {

class DrainPacer {
 public:
  static constexpr std::size_t kBudgetBytes = 2048;
  static constexpr std::uint64_t kMaxPauseUs = 20'000;
  static constexpr std::uint64_t kBusyBytesPerSecond = 8'000;

  // A drain that read `bytes` has just ended at now_us (steady clock): the pause in µs
  // before the next poll (0: poll at once). `busy_allowed` false (no stream attached)
  // never pauses, so request/reply exchanges keep their latency.
  std::uint64_t after_drain(std::size_t bytes, std::uint64_t now_us, bool busy_allowed);

 private:
  std::uint64_t last_us_ = 0;
  bool have_last_ = false;
};

}  // namespace calib::drivers
