// SPDX-License-Identifier: MIT
// DeviceInfo payload codec (reply to GET_INFO).
//
// Layout (little-endian): vendor, model, serial, firmware as char[24] each, NUL-padded
// (a string of 24 bytes has no terminator) | protocol_version u8 | flash_slots u8 |
// range_g u16 | counts_per_g f32 | rate_hz u32 | capabilities u16 | n_rates u8 |
// reserved u8 (0) | rates_hz u32[n_rates]  — 112 + 4·n_rates bytes, n_rates ≤ 16.
// The parser survives any payload: wrong length, too many rates, non-zero bytes after a
// string's NUL, a non-finite or non-positive sensitivity are errors, never a crash.
#include <cmath>
#include <cstring>

#include "byte_io.hpp"
#include "calib/proto/wire.hpp"

namespace calib::proto {
namespace {

constexpr std::size_t kInfoFixedSize = 4 * kInfoStringSize + 16;

void put_string(detail::ByteWriter& w, const std::string& s) {
  std::array<std::uint8_t, kInfoStringSize> field{};
  std::memcpy(field.data(), s.data(), std::min(s.size(), field.size()));
  w.put_bytes(field);
}

Result<std::string> get_string(detail::ByteReader& r, std::string_view what) {
  const auto field = r.bytes(kInfoStringSize);
  std::size_t len = 0;
  while (len < field.size() && field[len] != 0) {
    ++len;
  }
  for (std::size_t i = len; i < field.size(); ++i) {
    if (field[i] != 0) {
      return fail(ErrorCode::kProtocol, "info: " + std::string(what) + " has bytes after its NUL");
    }
  }
  return std::string(reinterpret_cast<const char*>(field.data()), len);
}

}  // namespace

std::size_t encode_info(const DeviceInfo& info, PayloadBuffer& out) {
  detail::ByteWriter w(out);
  put_string(w, info.vendor);
  put_string(w, info.model);
  put_string(w, info.serial);
  put_string(w, info.firmware);
  const std::size_t n_rates = std::min(info.rates_hz.size(), kMaxRates);
  w.put_u8(info.protocol_version);
  w.put_u8(info.flash_slots);
  w.put_u16(info.range_g);
  w.put_f32(info.counts_per_g);
  w.put_u32(info.rate_hz);
  w.put_u16(info.capabilities);
  w.put_u8(static_cast<std::uint8_t>(n_rates));
  w.put_u8(0);
  for (std::size_t i = 0; i < n_rates; ++i) {
    w.put_u32(info.rates_hz[i]);
  }
  return w.size();
}

Result<DeviceInfo> parse_info(std::span<const std::uint8_t> payload) {
  if (payload.size() < kInfoFixedSize) {
    return fail(ErrorCode::kProtocol, "info: payload of " + std::to_string(payload.size()) + " bytes is too short");
  }
  detail::ByteReader r(payload);
  DeviceInfo info;
  std::string_view names[] = {"vendor", "model", "serial", "firmware"};
  std::string* fields[] = {&info.vendor, &info.model, &info.serial, &info.firmware};
  for (std::size_t i = 0; i < 4; ++i) {
    auto s = get_string(r, names[i]);
    if (!s) {
      return std::unexpected(s.error());
    }
    *fields[i] = std::move(*s);
  }
  info.protocol_version = r.u8();
  info.flash_slots = r.u8();
  info.range_g = r.u16();
  info.counts_per_g = r.f32();
  info.rate_hz = r.u32();
  info.capabilities = r.u16();
  const std::size_t n_rates = r.u8();
  const std::uint8_t reserved = r.u8();
  if (n_rates > kMaxRates) {
    return fail(ErrorCode::kProtocol, "info: " + std::to_string(n_rates) + " rates exceed the maximum of 16");
  }
  if (payload.size() != kInfoFixedSize + 4 * n_rates) {
    return fail(ErrorCode::kProtocol, "info: payload of " + std::to_string(payload.size()) + " bytes does not match " +
                                          std::to_string(n_rates) + " rates");
  }
  if (reserved != 0) {
    return fail(ErrorCode::kProtocol, "info: reserved byte is not zero");
  }
  if (!std::isfinite(info.counts_per_g) || info.counts_per_g <= 0.0F) {
    return fail(ErrorCode::kProtocol, "info: counts_per_g is not a positive finite number");
  }
  info.rates_hz.resize(n_rates);
  for (auto& rate : info.rates_hz) {
    rate = r.u32();
  }
  if (!r.ok()) {
    return fail(ErrorCode::kInternal, "info: reader overran a length-checked payload");
  }
  return info;
}

}  // namespace calib::proto
