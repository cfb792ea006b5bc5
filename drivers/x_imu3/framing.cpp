// SPDX-License-Identifier: MIT
// x-IMU3 message splitting and byte stuffing (see framing.hpp).
#include "x_imu3/framing.hpp"

namespace calib::drivers::ximu3 {

MessageKind message_kind(std::span<const std::uint8_t> m) noexcept {
  if (m.empty()) return MessageKind::kUnknown;
  const std::uint8_t b = m[0];
  if (b == '{') return MessageKind::kCommand;
  if (b == '^') return MessageKind::kMux;
  if (b >= 'A' && b <= 'Z') return MessageKind::kAscii;
  if (b >= 0x80) return MessageKind::kBinary;
  return MessageKind::kUnknown;
}

std::vector<std::uint8_t> stuff(std::span<const std::uint8_t> body) {
  std::vector<std::uint8_t> out;
  out.reserve(body.size() + 8);
  for (std::uint8_t b : body) {
    if (b == kEnd) {
      out.push_back(kEsc);
      out.push_back(kEscEnd);
    } else if (b == kEsc) {
      out.push_back(kEsc);
      out.push_back(kEscEsc);
    } else {
      out.push_back(b);
    }
  }
  out.push_back(kEnd);
  return out;
}

Result<std::vector<std::uint8_t>> unstuff(std::span<const std::uint8_t> m) {
  std::vector<std::uint8_t> out;
  out.reserve(m.size());
  for (std::size_t i = 0; i < m.size(); ++i) {
    if (m[i] != kEsc) {
      out.push_back(m[i]);
      continue;
    }
    if (i + 1 >= m.size()) return fail(ErrorCode::kCorrupt, "x-imu3: escape at end of message");
    const std::uint8_t next = m[++i];
    if (next == kEscEnd) {
      out.push_back(kEnd);
    } else if (next == kEscEsc) {
      out.push_back(kEsc);
    } else {
      return fail(ErrorCode::kCorrupt, "x-imu3: invalid escape sequence");
    }
  }
  return out;
}

void MessageSplitter::feed(std::span<const std::uint8_t> bytes, const Sink& sink) {
  for (std::uint8_t b : bytes) {
    if (b == kEnd) {
      ++stats_.messages;
      sink(buf_);
      buf_.clear();
      continue;
    }
    if (buf_.size() >= kMaxMessageBytes) {
      ++stats_.overruns;
      buf_.clear();
    }
    buf_.push_back(b);
  }
}

}  // namespace calib::drivers::ximu3
