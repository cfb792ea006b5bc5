// SPDX-License-Identifier: MIT
// WitMotion packet parser, decoders and command builders (see packets.hpp).
#include "witmotion/packets.hpp"

#include <bit>
#include <cmath>

namespace calib::drivers::witmotion {

std::uint8_t checksum(std::span<const std::uint8_t> first_ten) noexcept {
  unsigned sum = 0;
  for (std::uint8_t b : first_ten.first(std::min<std::size_t>(first_ten.size(), 10))) sum += b;
  return static_cast<std::uint8_t>(sum);
}

void PacketParser::feed(std::span<const std::uint8_t> bytes, const Sink& sink) {
  buf_.insert(buf_.end(), bytes.begin(), bytes.end());
  std::size_t at = 0;
  while (buf_.size() - at >= kPacketBytes) {
    const auto p = std::span(buf_).subspan(at, kPacketBytes);
    if (p[0] != kHeader) {
      ++at;
      ++stats_.bytes_discarded;
      continue;
    }
    if (checksum(p) != p[10]) {
      ++stats_.checksum_errors;
      ++at;
      ++stats_.bytes_discarded;
      continue;
    }
    Packet pk;
    pk.type = p[1];
    for (std::size_t i = 0; i < 4; ++i) {
      pk.words[i] = static_cast<std::int16_t>(p[2 + 2 * i] | (p[3 + 2 * i] << 8));
    }
    ++stats_.packets;
    sink(pk);
    at += kPacketBytes;
  }
  buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(at));
}

std::array<std::uint8_t, kPacketBytes> encode_packet(const Packet& p) noexcept {
  std::array<std::uint8_t, kPacketBytes> out{kHeader, p.type};
  for (std::size_t i = 0; i < 4; ++i) {
    const auto w = static_cast<std::uint16_t>(p.words[i]);
    out[2 + 2 * i] = static_cast<std::uint8_t>(w);
    out[3 + 2 * i] = static_cast<std::uint8_t>(w >> 8);
  }
  out[10] = checksum(out);
  return out;
}

Result<AccelReading> decode_accel(const Packet& p, double range_g) {
  if (p.type != kAccel) return fail(ErrorCode::kInvalidArgument, "witmotion: not an accel packet");
  AccelReading r;
  for (std::size_t i = 0; i < 3; ++i) r.accel_g[i] = p.words[i] / 32768.0 * range_g;
  r.temperature_c = p.words[3] / 100.0;
  return r;
}

Result<std::array<std::int16_t, 3>> accel_counts(const Packet& p) {
  if (p.type != kAccel) return fail(ErrorCode::kInvalidArgument, "witmotion: not an accel packet");
  return std::array<std::int16_t, 3>{p.words[0], p.words[1], p.words[2]};
}

Result<AngleReading> decode_angle(const Packet& p) {
  if (p.type != kAngle) return fail(ErrorCode::kInvalidArgument, "witmotion: not an angle packet");
  AngleReading r;
  for (std::size_t i = 0; i < 3; ++i) r.roll_pitch_yaw_deg[i] = p.words[i] / 32768.0 * 180.0;
  r.version = static_cast<std::uint16_t>(p.words[3]);
  return r;
}

Result<std::array<std::uint16_t, 4>> decode_register_read(const Packet& p) {
  if (p.type != kRegisterRead) return fail(ErrorCode::kInvalidArgument, "witmotion: not a register read reply");
  std::array<std::uint16_t, 4> out{};
  for (std::size_t i = 0; i < 4; ++i) out[i] = static_cast<std::uint16_t>(p.words[i]);
  return out;
}

std::array<std::uint8_t, 5> write_register(std::uint8_t reg, std::uint16_t value) noexcept {
  return {0xFF, 0xAA, reg, static_cast<std::uint8_t>(value), static_cast<std::uint8_t>(value >> 8)};
}
std::array<std::uint8_t, 5> read_register(std::uint8_t reg) noexcept {
  return write_register(kRegReadAddr, reg);
}
std::array<std::uint8_t, 5> unlock() noexcept {
  return write_register(kRegKey, kUnlockKey);
}
std::array<std::uint8_t, 5> save() noexcept {
  return write_register(kRegSave, 0x0000);
}
std::array<std::uint8_t, 5> restart() noexcept {
  return write_register(kRegSave, 0x00FF);
}

std::vector<std::uint8_t> offset_write_sequence(const std::array<std::int16_t, 3>& offsets) {
  std::vector<std::uint8_t> out;
  auto add = [&](const std::array<std::uint8_t, 5>& c) { out.insert(out.end(), c.begin(), c.end()); };
  add(unlock());
  for (std::uint8_t i = 0; i < 3; ++i) {
    add(write_register(static_cast<std::uint8_t>(kRegAxOffset + i), static_cast<std::uint16_t>(offsets[i])));
  }
  add(save());
  return out;
}

namespace {
constexpr std::array<std::pair<std::uint8_t, double>, 10> kRates{
    {{1, 0.2}, {2, 0.5}, {3, 1.0}, {4, 2.0}, {5, 5.0}, {6, 10.0}, {7, 20.0}, {8, 50.0}, {9, 100.0}, {0x0B, 200.0}}};
}  // namespace

std::optional<std::uint8_t> rate_code(double hz) noexcept {
  for (const auto& [code, r] : kRates) {
    if (std::abs(r - hz) < 1e-9) return code;
  }
  return std::nullopt;
}

std::optional<double> rate_hz(std::uint8_t code) noexcept {
  for (const auto& [c, r] : kRates) {
    if (c == code) return r;
  }
  return std::nullopt;
}

std::optional<std::uint8_t> highest_rate_code(std::uint16_t rsw, std::uint16_t baud_code) noexcept {
  constexpr std::array<double, 9> kBaud{4800, 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600};
  if (baud_code < 1 || baud_code > kBaud.size()) return std::nullopt;
  const int packets = std::popcount(static_cast<unsigned>(rsw & 0x07FF));  // 0x50..0x5A
  if (packets == 0) return std::nullopt;
  const double max_hz = 0.9 * kBaud[baud_code - 1] / 10.0 / (kPacketBytes * static_cast<double>(packets));
  std::optional<std::uint8_t> best;
  for (const auto& [code, hz] : kRates) {
    if (hz <= max_hz) best = code;  // kRates ascends
  }
  return best;
}

std::optional<double> accel_range_g(std::uint16_t code) noexcept {
  if (code > 3) return std::nullopt;
  return 2.0 * static_cast<double>(1U << code);
}

Result<double> offset_counts_per_lsb(std::int32_t delta_register, double delta_counts) {
  if (delta_register == 0) return fail(ErrorCode::kInvalidArgument, "witmotion: zero register step");
  // output = measured − offset: raising the register lowers the output.
  const double k = -delta_counts / static_cast<double>(delta_register);
  if (!(k > 1e-6) || !std::isfinite(k)) {
    return fail(ErrorCode::kVerifyFailed, "witmotion: the offset register did not move the output the expected way");
  }
  return k;
}

Result<std::int16_t> offset_register_for(double bias_counts, double counts_per_lsb) {
  if (!(counts_per_lsb > 0.0)) return fail(ErrorCode::kInvalidArgument, "witmotion: unit must be positive");
  const double v = std::round(bias_counts / counts_per_lsb);
  if (!(v >= -32768.0 && v <= 32767.0)) return fail(ErrorCode::kInvalidArgument, "witmotion: offset out of int16");
  return static_cast<std::int16_t>(v);
}

}  // namespace calib::drivers::witmotion
