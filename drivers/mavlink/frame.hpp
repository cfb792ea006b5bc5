// SPDX-License-Identifier: MIT
// MAVLink v1/v2 framing: the X.25 CRC with CRC_EXTRA, the table of the messages calibd
// needs, frame encoding (v2 trims trailing zero payload bytes) and a streaming parser.
//
// The parser's problem: a serial port opened mid-stream, line noise and the many messages
// a flight controller sends that calibd does not know. It survives them by sliding one
// byte past any start byte whose frame is incomplete-garbage, fails its CRC, carries an
// unknown incompatibility flag or a message id outside the table, so a stray 0xFE/0xFD
// inside garbage never hides the real frame that follows it. Payloads shorter than the
// message's full length (v2 truncation, v1 without extensions) are zero-filled.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "calib/result.hpp"

namespace calib::drivers::mavlink {

inline constexpr std::uint8_t kStxV1 = 0xFE;
inline constexpr std::uint8_t kStxV2 = 0xFD;
inline constexpr std::uint8_t kIncompatSigned = 0x01;
inline constexpr std::size_t kSignatureBytes = 13;

enum MsgId : std::uint32_t {
  kHeartbeat = 0,
  kParamRequestRead = 20,
  kParamRequestList = 21,
  kParamValue = 22,
  kParamSet = 23,
  kScaledImu = 26,
  kRawImu = 27,
  kCommandLong = 76,
  kCommandAck = 77,
  kHighresImu = 105,
  kScaledImu2 = 116,
  kScaledImu3 = 129,
  kStatustext = 253,
};

struct MsgInfo {
  std::uint32_t id;
  std::uint8_t crc_extra;
  std::uint8_t base_len;  // MAVLink 1 fields
  std::uint8_t full_len;  // with the v2 extension fields
};

// The message's table entry, or nullopt for a message calibd does not know.
std::optional<MsgInfo> msg_info(std::uint32_t msgid) noexcept;

// CRC-16/MCRF4XX (X.25): init 0xFFFF, no final XOR.
std::uint16_t crc_x25(std::span<const std::uint8_t> bytes, std::uint16_t crc = 0xFFFF) noexcept;
std::uint16_t crc_x25_byte(std::uint8_t byte, std::uint16_t crc) noexcept;

struct Frame {
  int version = 2;  // 1 or 2
  std::uint8_t incompat = 0;
  std::uint8_t compat = 0;
  std::uint8_t seq = 0;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
  std::uint32_t msgid = 0;
  std::uint8_t wire_len = 0;          // payload bytes on the wire
  std::vector<std::uint8_t> payload;  // zero-filled to the full length
};

struct FrameHeader {
  int version = 2;
  std::uint8_t seq = 0;
  std::uint8_t sysid = 0;
  std::uint8_t compid = 0;
};

// Encodes one frame around `payload` (the full-length payload of a known message). v1
// sends the base fields only; v2 strips trailing zero bytes, keeping at least one.
Result<std::vector<std::uint8_t>> encode_frame(const FrameHeader& header, std::uint32_t msgid,
                                               std::span<const std::uint8_t> payload);

struct ParserStats {
  std::uint64_t frames = 0;
  std::uint64_t crc_errors = 0;      // a known message whose CRC failed
  std::uint64_t unknown_frames = 0;  // a start byte followed by an unknown id or flags
  std::uint64_t bytes_discarded = 0;
};

class FrameParser {
 public:
  using Sink = std::function<void(const Frame&)>;
  void feed(std::span<const std::uint8_t> bytes, const Sink& sink);
  const ParserStats& stats() const noexcept { return stats_; }

 private:
  // Examines buf from its start: 0 = need more bytes, >0 = consumed that many.
  std::size_t try_frame(std::span<const std::uint8_t> buf, const Sink& sink);
  std::vector<std::uint8_t> buf_;
  ParserStats stats_;
};

}  // namespace calib::drivers::mavlink
