// SPDX-License-Identifier: MIT
// Frame encoder and the streaming decoder's per-frame step (see calib/proto/wire.hpp).
//
// A receiver sees partial reads, garbage after hotplug or at a wrong baud rate, frames torn
// by a reset, flipped bits and endless runs without a 0x00. The decoder survives all of
// them the same way: bytes accumulate until a 0x00 delimiter; the run is then checked in
// this order — length (of an oversize run only 512 bytes are stored, the rest counted),
// COBS structure, decoded length, CRC-32C, protocol version — and dropped whole on the
// first failure, so the next frame starts clean after the next 0x00. Nothing is allocated.
// The CRC-32C over the decoded frame detects every error of up to 5 bits within it
// (Hamming distance 6 up to 5243 bits, Koopman) and leaves ~2⁻³² for the rest — including
// flips of COBS code bytes, which move zeros around and are caught by COBS structure or CRC.
#include <cstring>

#include "calib/proto/cobs.hpp"
#include "calib/proto/wire.hpp"
#include "cobs_core.hpp"

namespace calib::proto {
namespace {

void put_u16_le(std::uint8_t* p, std::uint16_t v) noexcept {
  p[0] = static_cast<std::uint8_t>(v);
  p[1] = static_cast<std::uint8_t>(v >> 8);
}

void put_u32_le(std::uint8_t* p, std::uint32_t v) noexcept {
  for (int i = 0; i < 4; ++i) {
    p[i] = static_cast<std::uint8_t>(v >> (8 * i));
  }
}

std::uint32_t get_u32_le(const std::uint8_t* p) noexcept {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}

}  // namespace

Result<std::size_t> encode_frame(MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload,
                                 std::span<std::uint8_t> out) {
  if (payload.size() > kMaxPayload) {
    return fail(ErrorCode::kInvalidArgument, "encode_frame: payload of " + std::to_string(payload.size()) +
                                                 " bytes exceeds " + std::to_string(kMaxPayload));
  }
  std::array<std::uint8_t, kMaxDecodedFrame> raw{};
  raw[0] = kProtocolVersion;
  raw[1] = static_cast<std::uint8_t>(type);
  put_u16_le(raw.data() + 2, seq);
  if (!payload.empty()) {
    std::memcpy(raw.data() + kHeaderSize, payload.data(), payload.size());
  }
  const std::size_t body = kHeaderSize + payload.size();
  put_u32_le(raw.data() + body, cal_crc32c(0, raw.data(), body));
  const std::size_t decoded = body + kCrcSize;
  const std::size_t need = cobs_max_encoded_size(decoded) + 1;
  if (out.size() < need) {
    return fail(ErrorCode::kInvalidArgument, "encode_frame: output buffer of " + std::to_string(out.size()) +
                                                 " bytes, need " + std::to_string(need));
  }
  const std::size_t n = detail::cobs_encode_core(raw.data(), decoded, out.data(), out.size() - 1);
  out[n] = 0;
  return n + 1;
}

bool FrameDecoder::finish_frame(FrameView& view) noexcept {
  const std::size_t n = len_;
  len_ = 0;
  if (n == 0) {
    return false;  // back-to-back delimiters: an idle line or a flush, not an error
  }
  if (n > kMaxEncodedFrame - 1) {
    ++stats_.oversize;
    ++stats_.frames_rejected;
    stats_.bytes_discarded += n;
    return false;
  }
  const std::size_t decoded = detail::cobs_decode_in_place(buf_.data(), n, kMaxDecodedFrame);
  if (decoded == detail::kCobsFailed || decoded < kHeaderSize + kCrcSize ||
      get_u32_le(buf_.data() + decoded - kCrcSize) != cal_crc32c(0, buf_.data(), decoded - kCrcSize) ||
      buf_[0] != kProtocolVersion) {
    ++stats_.frames_rejected;
    stats_.bytes_discarded += n;
    return false;
  }
  ++stats_.frames_ok;
  view.header.version = buf_[0];
  view.header.type = static_cast<MsgType>(buf_[1]);
  view.header.seq = static_cast<std::uint16_t>(buf_[2] | (buf_[3] << 8));
  view.payload = std::span<const std::uint8_t>(buf_.data() + kHeaderSize, decoded - kHeaderSize - kCrcSize);
  return true;
}

}  // namespace calib::proto
