// SPDX-License-Identifier: MIT
// x-IMU3 framing: every message ends with LF (0x0A), which occurs nowhere else; binary
// messages escape it SLIP-style (0x0A → DB DC, 0xDB → DB DD). The splitter's problem: a
// port opened mid-message, line noise, and a peer that never sends LF. It survives them as
// x-io's receiver does: the first (torn) message is reported like any other and rejected
// by its parser, and a message longer than 4096 bytes resets the buffer (counted).
#pragma once

#include <cstdint>
#include <functional>
#include <span>
#include <string_view>
#include <vector>

#include "calib/result.hpp"

namespace calib::drivers::ximu3 {

inline constexpr std::uint8_t kEnd = 0x0A;
inline constexpr std::uint8_t kEsc = 0xDB;
inline constexpr std::uint8_t kEscEnd = 0xDC;
inline constexpr std::uint8_t kEscEsc = 0xDD;
inline constexpr std::size_t kMaxMessageBytes = 4096;

enum class MessageKind : std::uint8_t { kCommand, kMux, kAscii, kBinary, kUnknown };

// By the first byte: '{' command/JSON, '^' mux, 'A'..'Z' ASCII data, ≥ 0x80 binary data.
MessageKind message_kind(std::span<const std::uint8_t> message) noexcept;

// Stuffs a binary message body (id + payload) and appends the terminating LF.
std::vector<std::uint8_t> stuff(std::span<const std::uint8_t> body);
// Un-stuffs a binary message (without its LF). kCorrupt on DB followed by anything but DC/DD.
Result<std::vector<std::uint8_t>> unstuff(std::span<const std::uint8_t> message);

struct SplitterStats {
  std::uint64_t messages = 0;
  std::uint64_t overruns = 0;
};

class MessageSplitter {
 public:
  using Sink = std::function<void(std::span<const std::uint8_t> message)>;  // without the LF
  void feed(std::span<const std::uint8_t> bytes, const Sink& sink);
  const SplitterStats& stats() const noexcept { return stats_; }

 private:
  std::vector<std::uint8_t> buf_;
  SplitterStats stats_;
};

inline std::string_view as_text(std::span<const std::uint8_t> m) {
  return {reinterpret_cast<const char*>(m.data()), m.size()};
}

}  // namespace calib::drivers::ximu3
