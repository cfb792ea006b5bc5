// SPDX-License-Identifier: MIT
// x-IMU3 JSON commands: one key/value object per LF-terminated message, acknowledged by
// the device echoing the key exactly as received, with the value it actually stored, or
// with {"<key>":{"error":"<text>"}}. Problem: replies interleave with data messages and
// may belong to an earlier, timed-out command; match_response() ties one to the request by
// the byte-exact key (an error object for another key is not this command's refusal), and
// any error object for this key is a refusal (kNak). Also: the ping reply, the
// calibration settings and the inverse of the device's own correction
// i_c = M·diag(s)·(i_u − b), so raw values can be recovered from calibrated output.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/result.hpp"

namespace calib::drivers::ximu3 {

inline constexpr std::string_view kKeyMisalignment = "accelerometer_misalignment";
inline constexpr std::string_view kKeySensitivity = "accelerometer_sensitivity";
inline constexpr std::string_view kKeyOffset = "accelerometer_offset";
inline constexpr std::string_view kKeyRateDivisor = "inertial_message_rate_divisor";

// {"key":value}\n (value null for a read or a plain command).
std::vector<std::uint8_t> encode_command(std::string_view key, const nlohmann::json& value = nullptr);

struct CommandResponse {
  std::string key;
  nlohmann::json value;
  std::optional<std::string> error;  // the device's text of {"key":{"error":"..."}}
};

// Parses a command message (without its LF). kProtocol for malformed JSON or not exactly
// one member.
Result<CommandResponse> parse_response(std::span<const std::uint8_t> message);
// The value of the response to the command `key`: kNotFound when the response belongs to
// another key, kNak (message = the device's text) for an error object.
Result<nlohmann::json> match_response(const CommandResponse& response, std::string_view key);

struct PingReply {
  std::string interface;  // "USB", "Serial", "Bluetooth", "TCP", "UDP"
  std::string name;
  std::string serial;
};
Result<PingReply> parse_ping(const CommandResponse& response);

struct AccelCalibration {
  std::array<double, 9> misalignment{1, 0, 0, 0, 1, 0, 0, 0, 1};  // row-major
  std::array<double, 3> sensitivity{1, 1, 1};
  std::array<double, 3> offset_g{0, 0, 0};
};

// Stores one of the three calibration responses into cal (kProtocol: wrong shape).
Result<void> apply_calibration_response(const CommandResponse& response, AccelCalibration& cal);
// The value to write for one of the three calibration keys (9 or 3 numbers).
nlohmann::json calibration_setting(const AccelCalibration& cal, std::string_view key);
// Equal in the device's number format: the settings are float (x-io's Fusion library, whose
// model the firmware applies, keeps them as float), so a value comes back rounded to float32
// and printed with its shortest digits: within 1e-6 relative (a few float32 steps), 1e-9 absolute.
bool same_in_device_format(double a, double b) noexcept;
bool same_settings(const AccelCalibration& a, const AccelCalibration& b) noexcept;
// The device's correction and its inverse, u = (M·diag(s))⁻¹·a + b.
std::array<double, 3> calibrate(const std::array<double, 3>& raw_g, const AccelCalibration& cal) noexcept;
Result<std::array<double, 3>> uncalibrate(const std::array<double, 3>& calibrated_g, const AccelCalibration& cal);

}  // namespace calib::drivers::ximu3
