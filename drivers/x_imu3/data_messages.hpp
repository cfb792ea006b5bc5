// SPDX-License-Identifier: MIT
// x-IMU3 data messages in both encodings. ASCII: "X,<timestamp µs>,<args>" with numbers to
// 4 decimals; binary: id (0x80 + letter), u64 LE timestamp, args as float32 LE, stuffed.
// Problem: layouts drift between firmware versions and the stream carries no checksum, so
// a message is accepted only if its argument count is one the table allows for its id
// (unknown ids: any whole number of floats); strings (notification, error) stay text.
#pragma once

#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/result.hpp"

namespace calib::drivers::ximu3 {

inline constexpr char kInertial = 'I';
inline constexpr char kTemperature = 'T';
inline constexpr char kHighGAccel = 'H';
inline constexpr char kNotification = 'N';
inline constexpr char kError = 'F';

struct DataMessage {
  char id = 0;  // the ASCII letter ('I' for Inertial, whatever the encoding)
  std::uint64_t timestamp_us = 0;
  std::vector<double> args;  // numeric messages
  std::string text;          // notification / error / serial accessory
};

struct InertialSample {
  std::uint64_t timestamp_us = 0;
  std::array<double, 3> gyro_dps{};
  std::array<double, 3> accel_g{};
};

// Argument counts the table allows for a numeric id; nullopt for an unknown or string id.
std::optional<std::vector<std::size_t>> allowed_arg_counts(char id) noexcept;
bool is_string_message(char id) noexcept;

// Parse one message (without its LF). kProtocol for anything malformed.
Result<DataMessage> parse_ascii_data(std::span<const std::uint8_t> message);
Result<DataMessage> parse_binary_data(std::span<const std::uint8_t> message);  // still stuffed
// Either encoding, by the first byte.
Result<DataMessage> parse_data(std::span<const std::uint8_t> message);

// Encoders (with the LF): 4 decimals for ASCII; float32 and stuffing for binary.
std::vector<std::uint8_t> encode_ascii_data(const DataMessage& m);
std::vector<std::uint8_t> encode_binary_data(const DataMessage& m);

Result<InertialSample> to_inertial(const DataMessage& m);
DataMessage from_inertial(const InertialSample& s);

}  // namespace calib::drivers::ximu3
