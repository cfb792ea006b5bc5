// SPDX-License-Identifier: MIT
// The MAVLink messages calibd uses, as plain structs with encode (full-length payload in
// wire order: fields sorted by size, largest first, extensions after) and decode (from a
// zero-filled payload as FrameParser delivers it). Units are those of the message spec.
#pragma once

#include <array>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "mavlink/frame.hpp"

namespace calib::drivers::mavlink {

inline constexpr std::uint8_t kAutopilotGeneric = 0;
inline constexpr std::uint8_t kAutopilotArduPilot = 3;
inline constexpr std::uint8_t kAutopilotInvalid = 8;  // sent by ground stations
inline constexpr std::uint8_t kAutopilotPx4 = 12;
inline constexpr std::uint8_t kMavTypeGcs = 6;

inline constexpr std::uint8_t kParamTypeInt32 = 6;
inline constexpr std::uint8_t kParamTypeReal32 = 9;

inline constexpr std::uint16_t kCmdPreflightCalibration = 241;
inline constexpr std::uint16_t kCmdPreflightStorage = 245;
inline constexpr std::uint16_t kCmdPreflightRebootShutdown = 246;
inline constexpr std::uint16_t kCmdSetMessageInterval = 511;

inline constexpr std::uint8_t kResultAccepted = 0;
inline constexpr std::uint8_t kResultTemporarilyRejected = 1;
inline constexpr std::uint8_t kResultDenied = 2;
inline constexpr std::uint8_t kResultUnsupported = 3;
inline constexpr std::uint8_t kResultFailed = 4;

struct Heartbeat {
  std::uint32_t custom_mode = 0;
  std::uint8_t type = 0;
  std::uint8_t autopilot = 0;
  std::uint8_t base_mode = 0;
  std::uint8_t system_status = 0;
  std::uint8_t mavlink_version = 3;
};

struct ParamRequestRead {
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::string param_id;  // used when param_index == -1
  std::int16_t param_index = -1;
};

struct ParamRequestList {
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
};

struct ParamValue {
  std::string param_id;
  float value = 0.0f;
  std::uint8_t param_type = kParamTypeReal32;
  std::uint16_t param_count = 0;
  std::uint16_t param_index = 0;
};

struct ParamSet {
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::string param_id;
  float value = 0.0f;
  std::uint8_t param_type = kParamTypeReal32;
};

struct CommandLong {
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
  std::uint16_t command = 0;
  std::uint8_t confirmation = 0;
  std::array<float, 7> param{};
};

struct CommandAck {
  std::uint16_t command = 0;
  std::uint8_t result = 0;
  std::uint8_t progress = 0;
  std::int32_t result_param2 = 0;
  std::uint8_t target_system = 0;
  std::uint8_t target_component = 0;
};

// SCALED_IMU (26), SCALED_IMU2 (116), SCALED_IMU3 (129): mG, mrad/s, mgauss, cdegC.
struct ScaledImu {
  std::uint32_t time_boot_ms = 0;
  std::array<std::int16_t, 3> acc_mg{};
  std::array<std::int16_t, 3> gyro_mrad_s{};
  std::array<std::int16_t, 3> mag_mgauss{};
  std::int16_t temperature_cdeg = 0;  // extension; 0 = not sent
};

struct RawImu {
  std::uint64_t time_usec = 0;
  std::array<std::int16_t, 3> acc{};
  std::array<std::int16_t, 3> gyro{};
  std::array<std::int16_t, 3> mag{};
  std::uint8_t id = 0;                // extension
  std::int16_t temperature_cdeg = 0;  // extension
};

struct HighresImu {
  std::uint64_t time_usec = 0;
  std::array<float, 3> acc_mps2{};
  std::array<float, 3> gyro_rad_s{};
  std::array<float, 3> mag_gauss{};
  float abs_pressure = 0, diff_pressure = 0, pressure_alt = 0, temperature_c = 0;
  std::uint16_t fields_updated = 0;
  std::uint8_t id = 0;  // extension
};

struct Statustext {
  std::uint8_t severity = 6;
  std::string text;  // ≤ 50 chars
};

// param_id on the wire: char[16], NUL-padded, no NUL when exactly 16 characters.
Result<std::array<std::uint8_t, 16>> param_id_to_wire(std::string_view id);
std::string param_id_from_wire(std::span<const std::uint8_t> field);

std::vector<std::uint8_t> encode(const Heartbeat& m);
Result<std::vector<std::uint8_t>> encode(const ParamRequestRead& m);
std::vector<std::uint8_t> encode(const ParamRequestList& m);
Result<std::vector<std::uint8_t>> encode(const ParamValue& m);
Result<std::vector<std::uint8_t>> encode(const ParamSet& m);
std::vector<std::uint8_t> encode(const CommandLong& m);
std::vector<std::uint8_t> encode(const CommandAck& m);
std::vector<std::uint8_t> encode(const ScaledImu& m);
std::vector<std::uint8_t> encode(const RawImu& m);
std::vector<std::uint8_t> encode(const HighresImu& m);

// Decoders take a frame of the matching msgid (kInvalidArgument otherwise).
Result<Heartbeat> decode_heartbeat(const Frame& f);
Result<ParamRequestRead> decode_param_request_read(const Frame& f);
Result<ParamRequestList> decode_param_request_list(const Frame& f);
Result<ParamValue> decode_param_value(const Frame& f);
Result<ParamSet> decode_param_set(const Frame& f);
Result<CommandLong> decode_command_long(const Frame& f);
Result<CommandAck> decode_command_ack(const Frame& f);
Result<ScaledImu> decode_scaled_imu(const Frame& f);  // msgid 26, 116 or 129
Result<RawImu> decode_raw_imu(const Frame& f);
Result<HighresImu> decode_highres_imu(const Frame& f);
Result<Statustext> decode_statustext(const Frame& f);

// COMMAND_LONG MAV_CMD_SET_MESSAGE_INTERVAL: interval_us −1 disables, 0 restores the default.
CommandLong set_message_interval(std::uint8_t target_system, std::uint8_t target_component, std::uint32_t msgid,
                                 float interval_us);

}  // namespace calib::drivers::mavlink
