// SPDX-License-Identifier: MIT
// Calibration payload codecs: CAL_STAGE (one serialized record) and CAL_INFO.
//
// CAL_INFO layout (little-endian): active_slot u8 (0xFF: none) | flags u8 (bit 0: a record
// follows; other bits 0) | reserved u16 (0) | generation u32 | record (128 bytes, only with
// bit 0). The record is checked by cal_record_parse (magic, version, CRC-32C, values) and
// its generation must equal the header's, so a record torn or spliced in transit or in
// flash is reported as corrupt rather than applied.
#include "byte_io.hpp"
#include "calib/proto/wire.hpp"

namespace calib::proto {
namespace {

constexpr std::size_t kCalInfoHeaderSize = 8;
constexpr std::uint8_t kCalInfoHasRecord = 0x01;

Result<cal_record> parse_record_bytes(std::span<const std::uint8_t> bytes) {
  cal_record rec{};
  switch (cal_record_parse(bytes.data(), &rec)) {
    case CAL_RECORD_OK:
      return rec;
    case CAL_RECORD_BAD_MAGIC:
      return fail(ErrorCode::kCorrupt, "calibration record: bad magic");
    case CAL_RECORD_BAD_VERSION:
      return fail(ErrorCode::kUnsupported, "calibration record: unknown format version");
    case CAL_RECORD_BAD_CRC:
      return fail(ErrorCode::kCorrupt, "calibration record: CRC-32C mismatch");
    default:
      return fail(ErrorCode::kCorrupt, "calibration record: invalid value (model, flags, reserved or non-finite)");
  }
}

}  // namespace

std::size_t encode_cal_record(const cal_record& rec, PayloadBuffer& out) {
  cal_record_serialize(&rec, out.data());
  return CAL_RECORD_SIZE;
}

Result<cal_record> parse_cal_record(std::span<const std::uint8_t> payload) {
  if (payload.size() != CAL_RECORD_SIZE) {
    return fail(ErrorCode::kProtocol,
                "cal_stage: payload of " + std::to_string(payload.size()) + " bytes, expected 128");
  }
  return parse_record_bytes(payload);
}

std::size_t encode_cal_info(const CalInfo& info, PayloadBuffer& out) {
  detail::ByteWriter w(out);
  w.put_u8(info.active_slot);
  w.put_u8(info.has_record ? kCalInfoHasRecord : 0);
  w.put_u16(0);
  w.put_u32(info.generation);
  if (info.has_record) {
    std::array<std::uint8_t, CAL_RECORD_SIZE> rec{};
    cal_record_serialize(&info.record, rec.data());
    w.put_bytes(rec);
  }
  return w.size();
}

Result<CalInfo> parse_cal_info(std::span<const std::uint8_t> payload) {
  if (payload.size() != kCalInfoHeaderSize && payload.size() != kCalInfoHeaderSize + CAL_RECORD_SIZE) {
    return fail(ErrorCode::kProtocol,
                "cal_info: payload of " + std::to_string(payload.size()) + " bytes, expected 8 or 136");
  }
  detail::ByteReader r(payload);
  CalInfo info;
  info.active_slot = r.u8();
  const std::uint8_t flags = r.u8();
  const std::uint16_t reserved = r.u16();
  info.generation = r.u32();
  if ((flags & ~kCalInfoHasRecord) != 0 || reserved != 0) {
    return fail(ErrorCode::kProtocol, "cal_info: unknown flag bits or non-zero reserved field");
  }
  info.has_record = (flags & kCalInfoHasRecord) != 0;
  if (info.has_record != (payload.size() == kCalInfoHeaderSize + CAL_RECORD_SIZE)) {
    return fail(ErrorCode::kProtocol, "cal_info: record flag does not match the payload length");
  }
  if (!info.has_record) {
    return info;
  }
  auto rec = parse_record_bytes(r.bytes(CAL_RECORD_SIZE));
  if (!rec) {
    return std::unexpected(rec.error());
  }
  if (rec->generation != info.generation) {
    return fail(ErrorCode::kCorrupt, "cal_info: record generation differs from the header's");
  }
  info.record = *rec;
  return info;
}

}  // namespace calib::proto
