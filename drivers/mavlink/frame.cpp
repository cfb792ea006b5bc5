// SPDX-License-Identifier: MIT
// MAVLink framing, CRC and the streaming parser (see frame.hpp).
#include "mavlink/frame.hpp"

#include <algorithm>

namespace calib::drivers::mavlink {
namespace {

// id, CRC_EXTRA, base length, full length (mavlink/mavlink common.xml / minimal.xml).
constexpr std::array<MsgInfo, 13> kMessages{{
    {kHeartbeat, 50, 9, 9},
    {kParamRequestRead, 214, 20, 20},
    {kParamRequestList, 159, 2, 2},
    {kParamValue, 220, 25, 25},
    {kParamSet, 168, 23, 23},
    {kScaledImu, 170, 22, 24},
    {kRawImu, 144, 26, 29},
    {kCommandLong, 152, 33, 33},
    {kCommandAck, 143, 3, 10},
    {kHighresImu, 93, 62, 63},
    {kScaledImu2, 76, 22, 24},
    {kScaledImu3, 46, 22, 24},
    {kStatustext, 83, 51, 54},
}};

constexpr std::size_t kV1Header = 6;   // STX len seq sys comp msgid
constexpr std::size_t kV2Header = 10;  // STX len incompat compat seq sys comp msgid×3

}  // namespace

std::optional<MsgInfo> msg_info(std::uint32_t msgid) noexcept {
  for (const MsgInfo& m : kMessages) {
    if (m.id == msgid) return m;
  }
  return std::nullopt;
}

std::uint16_t crc_x25_byte(std::uint8_t byte, std::uint16_t crc) noexcept {
  std::uint8_t tmp = byte ^ static_cast<std::uint8_t>(crc & 0xFF);
  tmp ^= static_cast<std::uint8_t>(tmp << 4);
  return static_cast<std::uint16_t>((crc >> 8) ^ (tmp << 8) ^ (tmp << 3) ^ (tmp >> 4));
}

std::uint16_t crc_x25(std::span<const std::uint8_t> bytes, std::uint16_t crc) noexcept {
  for (std::uint8_t b : bytes) crc = crc_x25_byte(b, crc);
  return crc;
}

Result<std::vector<std::uint8_t>> encode_frame(const FrameHeader& h, std::uint32_t msgid,
                                               std::span<const std::uint8_t> payload) {
  const auto info = msg_info(msgid);
  if (!info) return fail(ErrorCode::kUnsupported, "mavlink: no CRC_EXTRA for message " + std::to_string(msgid));
  if (payload.size() != info->full_len) {
    return fail(ErrorCode::kInvalidArgument, "mavlink: payload of message " + std::to_string(msgid) + " must be " +
                                                 std::to_string(info->full_len) + " bytes");
  }
  std::vector<std::uint8_t> out;
  std::size_t len = 0;
  if (h.version == 1) {
    if (msgid > 0xFF) return fail(ErrorCode::kInvalidArgument, "mavlink: v1 carries 8-bit message ids only");
    len = info->base_len;
    out = {kStxV1, static_cast<std::uint8_t>(len), h.seq, h.sysid, h.compid, static_cast<std::uint8_t>(msgid)};
  } else if (h.version == 2) {
    len = payload.size();
    while (len > 1 && payload[len - 1] == 0) --len;
    out = {kStxV2,
           static_cast<std::uint8_t>(len),
           0,
           0,
           h.seq,
           h.sysid,
           h.compid,
           static_cast<std::uint8_t>(msgid),
           static_cast<std::uint8_t>(msgid >> 8),
           static_cast<std::uint8_t>(msgid >> 16)};
  } else {
    return fail(ErrorCode::kInvalidArgument, "mavlink: version must be 1 or 2");
  }
  out.insert(out.end(), payload.begin(), payload.begin() + static_cast<std::ptrdiff_t>(len));
  std::uint16_t crc = crc_x25(std::span(out).subspan(1));
  crc = crc_x25_byte(info->crc_extra, crc);
  out.push_back(static_cast<std::uint8_t>(crc));
  out.push_back(static_cast<std::uint8_t>(crc >> 8));
  return out;
}

std::size_t FrameParser::try_frame(std::span<const std::uint8_t> buf, const Sink& sink) {
  const std::uint8_t stx = buf[0];
  if (stx != kStxV1 && stx != kStxV2) return 1;
  const std::size_t header = stx == kStxV1 ? kV1Header : kV2Header;
  if (buf.size() < header) return 0;
  const std::size_t len = buf[1];
  Frame f;
  if (stx == kStxV1) {
    f.version = 1;
    f.seq = buf[2];
    f.sysid = buf[3];
    f.compid = buf[4];
    f.msgid = buf[5];
  } else {
    f.version = 2;
    f.incompat = buf[2];
    f.compat = buf[3];
    f.seq = buf[4];
    f.sysid = buf[5];
    f.compid = buf[6];
    f.msgid = buf[7] | (buf[8] << 8) | (static_cast<std::uint32_t>(buf[9]) << 16);
  }
  const auto info = msg_info(f.msgid);
  if (!info || (f.incompat & ~kIncompatSigned) != 0) {
    ++stats_.unknown_frames;
    return 1;
  }
  const std::size_t sig = (f.incompat & kIncompatSigned) ? kSignatureBytes : 0;
  const std::size_t total = header + len + 2 + sig;
  if (buf.size() < total) return 0;
  std::uint16_t crc = crc_x25(buf.subspan(1, header - 1 + len));
  crc = crc_x25_byte(info->crc_extra, crc);
  const std::uint16_t wire_crc = static_cast<std::uint16_t>(buf[header + len] | (buf[header + len + 1] << 8));
  if (crc != wire_crc) {
    ++stats_.crc_errors;
    return 1;
  }
  f.wire_len = static_cast<std::uint8_t>(len);
  f.payload.assign(info->full_len, 0);
  // Extension fields newer than this table are ignored (the CRC covered them).
  std::copy_n(buf.begin() + static_cast<std::ptrdiff_t>(header), std::min<std::size_t>(len, info->full_len),
              f.payload.begin());
  ++stats_.frames;
  sink(f);
  return total;
}

void FrameParser::feed(std::span<const std::uint8_t> bytes, const Sink& sink) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  std::size_t at = 0;
  while (at < buf_.size()) {
    const std::size_t n = try_frame(std::span(buf_).subspan(at), sink);
    if (n == 0) break;
    if (n == 1) ++stats_.bytes_discarded;
    at += n;
  }
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(at));
}

}  // namespace calib::drivers::mavlink
