// SPDX-License-Identifier: MIT
// WitMotion (WT901/JY901/HWT905 class) serial protocol: 11-byte output packets (0x55, type,
// 4 × int16 LE, checksum = low byte of the sum of bytes 0..9) and 5-byte commands
// (FF AA reg lo hi, no checksum, no ACK). The parser's problem: no terminator and no length,
// so a port opened mid-packet, or a dropped byte, misaligns everything after it. It
// survives by sliding one byte whenever the header or the checksum fails (as the official
// SDK does), so it realigns within one packet of clean data.
#pragma once

#include <array>
#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <vector>

#include "calib/result.hpp"

namespace calib::drivers::witmotion {

inline constexpr std::uint8_t kHeader = 0x55;
inline constexpr std::size_t kPacketBytes = 11;

enum PacketType : std::uint8_t {
  kTime = 0x50,
  kAccel = 0x51,
  kGyro = 0x52,
  kAngle = 0x53,
  kMag = 0x54,
  kQuaternion = 0x59,
  kRegisterRead = 0x5F,
};

enum Register : std::uint8_t {
  kRegSave = 0x00,
  kRegCalsw = 0x01,
  kRegRsw = 0x02,
  kRegRrate = 0x03,
  kRegBaud = 0x04,
  kRegAxOffset = 0x05,
  kRegAyOffset = 0x06,
  kRegAzOffset = 0x07,
  kRegAccRange = 0x21,
  kRegReadAddr = 0x27,
  kRegVersion = 0x2E,
  kRegKey = 0x69,
};

inline constexpr std::uint16_t kUnlockKey = 0xB588;
inline constexpr double kUnlockWindowS = 10.0;  // writes must follow the unlock within this

struct Packet {
  std::uint8_t type = 0;
  std::array<std::int16_t, 4> words{};
};

struct ParserStats {
  std::uint64_t packets = 0;
  std::uint64_t checksum_errors = 0;  // header found, sum wrong
  std::uint64_t bytes_discarded = 0;
};

class PacketParser {
 public:
  using Sink = std::function<void(const Packet&)>;
  void feed(std::span<const std::uint8_t> bytes, const Sink& sink);
  const ParserStats& stats() const noexcept { return stats_; }

 private:
  std::vector<std::uint8_t> buf_;
  ParserStats stats_;
};

std::uint8_t checksum(std::span<const std::uint8_t> first_ten) noexcept;
std::array<std::uint8_t, kPacketBytes> encode_packet(const Packet& p) noexcept;

struct AccelReading {
  std::array<double, 3> accel_g{};
  double temperature_c = 0.0;
};

// 0x51: a = v/32768·range_g (16 g default), T = v/100 °C.
Result<AccelReading> decode_accel(const Packet& p, double range_g = 16.0);
// Raw int16 counts of an accel packet (what the offset registers act on).
Result<std::array<std::int16_t, 3>> accel_counts(const Packet& p);

struct AngleReading {
  std::array<double, 3> roll_pitch_yaw_deg{};
  std::uint16_t version = 0;  // the 4th word of 0x53 on WT901-class firmware
};
// 0x53: v/32768·180°.
Result<AngleReading> decode_angle(const Packet& p);

// 0x5F: four consecutive registers from the requested address.
Result<std::array<std::uint16_t, 4>> decode_register_read(const Packet& p);

// Commands.
std::array<std::uint8_t, 5> write_register(std::uint8_t reg, std::uint16_t value) noexcept;
std::array<std::uint8_t, 5> read_register(std::uint8_t reg) noexcept;  // FF AA 27 reg 00
std::array<std::uint8_t, 5> unlock() noexcept;                         // FF AA 69 88 B5
std::array<std::uint8_t, 5> save() noexcept;                           // FF AA 00 00 00
std::array<std::uint8_t, 5> restart() noexcept;                        // FF AA 00 FF 00

// An offset write as the device needs it: unlock, the three offset registers, save.
std::vector<std::uint8_t> offset_write_sequence(const std::array<std::int16_t, 3>& offsets);

// RRATE codes: 1 = 0.2 Hz … 6 = 10 Hz, 7 = 20, 8 = 50, 9 = 100, 0x0B = 200 Hz.
std::optional<std::uint8_t> rate_code(double hz) noexcept;
std::optional<double> rate_hz(std::uint8_t code) noexcept;
// The highest RRATE code whose stream of the RSW-selected packets (11 bytes each) fits in
// 90 % of the BAUD code's bytes/s (1 = 4800 … 9 = 921600 baud, 10 bits a byte), capped at
// 200 Hz; none for an unknown baud code or no packet selected.
std::optional<std::uint8_t> highest_rate_code(std::uint16_t rsw, std::uint16_t baud_code) noexcept;
// ACCRANGE (0x21) code 0..3 → 2/4/8/16 g.
std::optional<double> accel_range_g(std::uint16_t code) noexcept;

// The offset register's unit, measured: registers changed by delta_register moved the
// accel output by delta_counts (output = measured − offset). counts per register LSB.
Result<double> offset_counts_per_lsb(std::int32_t delta_register, double delta_counts);
// The register value that removes bias_counts, in the measured unit (kInvalidArgument if it
// does not fit int16).
Result<std::int16_t> offset_register_for(double bias_counts, double counts_per_lsb);

}  // namespace calib::drivers::witmotion
