// SPDX-License-Identifier: MIT
// Small fixed-size payload codecs: u32 arguments (SET_RATE rate_hz, CAL_COMMIT and
// CAL_CONFIRM generation), SET_OUTPUT_MODE, ACK and NAK.
//
// Layouts (little-endian): u32 = value u32 (4 bytes) | output mode = mode u8 (1 byte) |
// ACK = acked_type u8, acked_seq u16 (3 bytes) | NAK = refused_type u8, refused_seq u16,
// code u16 (5 bytes). Each parser accepts exactly its length; an unknown output mode and
// NAK code 0 are errors. Any refused/acked type byte is accepted, because a device NAKs
// types it does not know (kUnknownType) by echoing them.
#include "byte_io.hpp"
#include "calib/proto/wire.hpp"

namespace calib::proto {
namespace {

Result<void> expect_size(std::span<const std::uint8_t> payload, std::size_t size, std::string_view what) {
  if (payload.size() != size) {
    return fail(ErrorCode::kProtocol, std::string(what) + ": payload of " + std::to_string(payload.size()) +
                                          " bytes, expected " + std::to_string(size));
  }
  return {};
}

}  // namespace

std::size_t encode_u32(std::uint32_t value, PayloadBuffer& out) {
  detail::ByteWriter w(out);
  w.put_u32(value);
  return w.size();
}

Result<std::uint32_t> parse_u32(std::span<const std::uint8_t> payload) {
  if (auto ok = expect_size(payload, 4, "u32"); !ok) {
    return std::unexpected(ok.error());
  }
  return detail::ByteReader(payload).u32();
}

std::size_t encode_output_mode(OutputMode mode, PayloadBuffer& out) {
  out[0] = static_cast<std::uint8_t>(mode);
  return 1;
}

Result<OutputMode> parse_output_mode(std::span<const std::uint8_t> payload) {
  if (auto ok = expect_size(payload, 1, "output_mode"); !ok) {
    return std::unexpected(ok.error());
  }
  if (payload[0] > static_cast<std::uint8_t>(OutputMode::kCalibrated)) {
    return fail(ErrorCode::kProtocol, "output_mode: unknown mode " + std::to_string(payload[0]));
  }
  return static_cast<OutputMode>(payload[0]);
}

std::size_t encode_ack(const Ack& ack, PayloadBuffer& out) {
  detail::ByteWriter w(out);
  w.put_u8(static_cast<std::uint8_t>(ack.acked_type));
  w.put_u16(ack.acked_seq);
  return w.size();
}

Result<Ack> parse_ack(std::span<const std::uint8_t> payload) {
  if (auto ok = expect_size(payload, 3, "ack"); !ok) {
    return std::unexpected(ok.error());
  }
  detail::ByteReader r(payload);
  Ack ack;
  ack.acked_type = static_cast<MsgType>(r.u8());
  ack.acked_seq = r.u16();
  return ack;
}

std::size_t encode_nak(const Nak& nak, PayloadBuffer& out) {
  detail::ByteWriter w(out);
  w.put_u8(static_cast<std::uint8_t>(nak.refused_type));
  w.put_u16(nak.refused_seq);
  w.put_u16(static_cast<std::uint16_t>(nak.code));
  return w.size();
}

Result<Nak> parse_nak(std::span<const std::uint8_t> payload) {
  if (auto ok = expect_size(payload, 5, "nak"); !ok) {
    return std::unexpected(ok.error());
  }
  detail::ByteReader r(payload);
  Nak nak;
  nak.refused_type = static_cast<MsgType>(r.u8());
  nak.refused_seq = r.u16();
  const std::uint16_t code = r.u16();
  if (code == 0) {
    return fail(ErrorCode::kProtocol, "nak: code 0 is not a reason");
  }
  nak.code = static_cast<NakCode>(code);
  return nak;
}

}  // namespace calib::proto
