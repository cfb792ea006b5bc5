// SPDX-License-Identifier: MIT
// Encoders and decoders of the MAVLink messages calibd uses (see messages.hpp). Field
// order follows the MAVLink wire rule: by type size, largest first, extensions last.
#include "mavlink/messages.hpp"

#include <algorithm>

#include "mavlink/le_bytes.hpp"

namespace calib::drivers::mavlink {
namespace {

Result<void> expect_msg(const Frame& f, std::uint32_t msgid) {
  const auto info = msg_info(msgid);
  if (f.msgid != msgid || !info || f.payload.size() < info->full_len) {
    return fail(ErrorCode::kInvalidArgument, "mavlink: frame is not message " + std::to_string(msgid));
  }
  return {};
}

void put_id(std::vector<std::uint8_t>& out, const std::array<std::uint8_t, 16>& id) {
  out.insert(out.end(), id.begin(), id.end());
}

void put_i16x3(std::vector<std::uint8_t>& out, const std::array<std::int16_t, 3>& v) {
  for (auto x : v) put_i16(out, x);
}

std::array<std::int16_t, 3> get_i16x3(std::span<const std::uint8_t> p, std::size_t at) {
  return {get_i16(p, at), get_i16(p, at + 2), get_i16(p, at + 4)};
}

}  // namespace

Result<std::array<std::uint8_t, 16>> param_id_to_wire(std::string_view id) {
  if (id.empty() || id.size() > 16) return fail(ErrorCode::kInvalidArgument, "mavlink: param_id must be 1..16 chars");
  std::array<std::uint8_t, 16> out{};
  std::copy(id.begin(), id.end(), out.begin());
  return out;
}

std::string param_id_from_wire(std::span<const std::uint8_t> field) {
  const std::size_t n = std::min<std::size_t>(field.size(), 16);
  std::string out;
  for (std::size_t i = 0; i < n && field[i] != 0; ++i) out.push_back(static_cast<char>(field[i]));
  return out;
}

std::vector<std::uint8_t> encode(const Heartbeat& m) {
  std::vector<std::uint8_t> out;
  put_u32(out, m.custom_mode);
  for (auto b : {m.type, m.autopilot, m.base_mode, m.system_status, m.mavlink_version}) put_u8(out, b);
  return out;
}

Result<std::vector<std::uint8_t>> encode(const ParamRequestRead& m) {
  std::array<std::uint8_t, 16> id{};
  if (m.param_index < 0) {
    auto w = param_id_to_wire(m.param_id);
    if (!w) return std::unexpected(w.error());
    id = *w;
  }
  std::vector<std::uint8_t> out;
  put_i16(out, m.param_index);
  put_u8(out, m.target_system);
  put_u8(out, m.target_component);
  put_id(out, id);
  return out;
}

std::vector<std::uint8_t> encode(const ParamRequestList& m) {
  return {m.target_system, m.target_component};
}

Result<std::vector<std::uint8_t>> encode(const ParamValue& m) {
  auto id = param_id_to_wire(m.param_id);
  if (!id) return std::unexpected(id.error());
  std::vector<std::uint8_t> out;
  put_f32(out, m.value);
  put_u16(out, m.param_count);
  put_u16(out, m.param_index);
  put_id(out, *id);
  put_u8(out, m.param_type);
  return out;
}

Result<std::vector<std::uint8_t>> encode(const ParamSet& m) {
  auto id = param_id_to_wire(m.param_id);
  if (!id) return std::unexpected(id.error());
  std::vector<std::uint8_t> out;
  put_f32(out, m.value);
  put_u8(out, m.target_system);
  put_u8(out, m.target_component);
  put_id(out, *id);
  put_u8(out, m.param_type);
  return out;
}

std::vector<std::uint8_t> encode(const CommandLong& m) {
  std::vector<std::uint8_t> out;
  for (float p : m.param) put_f32(out, p);
  put_u16(out, m.command);
  put_u8(out, m.target_system);
  put_u8(out, m.target_component);
  put_u8(out, m.confirmation);
  return out;
}

std::vector<std::uint8_t> encode(const CommandAck& m) {
  std::vector<std::uint8_t> out;
  put_u16(out, m.command);
  put_u8(out, m.result);
  put_u8(out, m.progress);
  put_u32(out, static_cast<std::uint32_t>(m.result_param2));
  put_u8(out, m.target_system);
  put_u8(out, m.target_component);
  return out;
}

std::vector<std::uint8_t> encode(const ScaledImu& m) {
  std::vector<std::uint8_t> out;
  put_u32(out, m.time_boot_ms);
  put_i16x3(out, m.acc_mg);
  put_i16x3(out, m.gyro_mrad_s);
  put_i16x3(out, m.mag_mgauss);
  put_i16(out, m.temperature_cdeg);
  return out;
}

std::vector<std::uint8_t> encode(const RawImu& m) {
  std::vector<std::uint8_t> out;
  put_u64(out, m.time_usec);
  put_i16x3(out, m.acc);
  put_i16x3(out, m.gyro);
  put_i16x3(out, m.mag);
  put_u8(out, m.id);
  put_i16(out, m.temperature_cdeg);
  return out;
}

std::vector<std::uint8_t> encode(const HighresImu& m) {
  std::vector<std::uint8_t> out;
  put_u64(out, m.time_usec);
  for (const auto* v : {&m.acc_mps2, &m.gyro_rad_s, &m.mag_gauss}) {
    for (float x : *v) put_f32(out, x);
  }
  for (float x : {m.abs_pressure, m.diff_pressure, m.pressure_alt, m.temperature_c}) put_f32(out, x);
  put_u16(out, m.fields_updated);
  put_u8(out, m.id);
  return out;
}

Result<Heartbeat> decode_heartbeat(const Frame& f) {
  if (auto r = expect_msg(f, kHeartbeat); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  return Heartbeat{get_u32(p, 0), p[4], p[5], p[6], p[7], p[8]};
}

Result<ParamRequestRead> decode_param_request_read(const Frame& f) {
  if (auto r = expect_msg(f, kParamRequestRead); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  return ParamRequestRead{p[2], p[3], param_id_from_wire(std::span(p).subspan(4, 16)), get_i16(p, 0)};
}

Result<ParamRequestList> decode_param_request_list(const Frame& f) {
  if (auto r = expect_msg(f, kParamRequestList); !r) return std::unexpected(r.error());
  return ParamRequestList{f.payload[0], f.payload[1]};
}

Result<ParamValue> decode_param_value(const Frame& f) {
  if (auto r = expect_msg(f, kParamValue); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  return ParamValue{param_id_from_wire(std::span(p).subspan(8, 16)), get_f32(p, 0), p[24], get_u16(p, 4),
                    get_u16(p, 6)};
}

Result<ParamSet> decode_param_set(const Frame& f) {
  if (auto r = expect_msg(f, kParamSet); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  return ParamSet{p[4], p[5], param_id_from_wire(std::span(p).subspan(6, 16)), get_f32(p, 0), p[22]};
}

Result<CommandLong> decode_command_long(const Frame& f) {
  if (auto r = expect_msg(f, kCommandLong); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  CommandLong m;
  for (std::size_t i = 0; i < 7; ++i) m.param[i] = get_f32(p, 4 * i);
  m.command = get_u16(p, 28);
  m.target_system = p[30];
  m.target_component = p[31];
  m.confirmation = p[32];
  return m;
}

Result<CommandAck> decode_command_ack(const Frame& f) {
  if (auto r = expect_msg(f, kCommandAck); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  return CommandAck{get_u16(p, 0), p[2], p[3], static_cast<std::int32_t>(get_u32(p, 4)), p[8], p[9]};
}

Result<ScaledImu> decode_scaled_imu(const Frame& f) {
  if (f.msgid != kScaledImu2 && f.msgid != kScaledImu3) {
    if (auto r = expect_msg(f, kScaledImu); !r) return std::unexpected(r.error());
  } else if (auto r = expect_msg(f, f.msgid); !r) {
    return std::unexpected(r.error());
  }
  const auto& p = f.payload;
  return ScaledImu{get_u32(p, 0), get_i16x3(p, 4), get_i16x3(p, 10), get_i16x3(p, 16), get_i16(p, 22)};
}

Result<RawImu> decode_raw_imu(const Frame& f) {
  if (auto r = expect_msg(f, kRawImu); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  return RawImu{get_u64(p, 0), get_i16x3(p, 8), get_i16x3(p, 14), get_i16x3(p, 20), p[26], get_i16(p, 27)};
}

Result<HighresImu> decode_highres_imu(const Frame& f) {
  if (auto r = expect_msg(f, kHighresImu); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  HighresImu m;
  m.time_usec = get_u64(p, 0);
  for (std::size_t i = 0; i < 3; ++i) {
    m.acc_mps2[i] = get_f32(p, 8 + 4 * i);
    m.gyro_rad_s[i] = get_f32(p, 20 + 4 * i);
    m.mag_gauss[i] = get_f32(p, 32 + 4 * i);
  }
  m.abs_pressure = get_f32(p, 44);
  m.diff_pressure = get_f32(p, 48);
  m.pressure_alt = get_f32(p, 52);
  m.temperature_c = get_f32(p, 56);
  m.fields_updated = get_u16(p, 60);
  m.id = p[62];
  return m;
}

Result<Statustext> decode_statustext(const Frame& f) {
  if (auto r = expect_msg(f, kStatustext); !r) return std::unexpected(r.error());
  const auto& p = f.payload;
  std::string text;
  for (std::size_t i = 1; i < 51 && p[i] != 0; ++i) text.push_back(static_cast<char>(p[i]));
  return Statustext{p[0], std::move(text)};
}

CommandLong set_message_interval(std::uint8_t target_system, std::uint8_t target_component, std::uint32_t msgid,
                                 float interval_us) {
  CommandLong c;
  c.target_system = target_system;
  c.target_component = target_component;
  c.command = kCmdSetMessageInterval;
  c.param[0] = static_cast<float>(msgid);
  c.param[1] = interval_us;
  return c;
}

}  // namespace calib::drivers::mavlink
