// SPDX-License-Identifier: MIT
// Simulated ArduPilot / PX4 flight controller (see mavlink_sim.hpp).
#include "families/mavlink_sim.hpp"

#include <bit>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace calib::mock::families {
namespace {

constexpr std::uint8_t kSysId = 1;
constexpr std::uint8_t kCompId = 1;
constexpr std::int64_t kHeartbeatNs = 1'000'000'000;
constexpr std::int64_t kMinIntervalNs = 2'000'000;  // 500 Hz at most
constexpr std::int64_t kAutosaveDelayNs = 300'000'000;
constexpr std::int64_t kAutosaveSpacingNs = 2'000'000'000;
constexpr char kAxes[3] = {'X', 'Y', 'Z'};

}  // namespace

MavlinkSim::MavlinkSim(Autopilot autopilot, const FamilyConfig& config, std::unique_ptr<PtyEndpoint> pty,
                       const Rig& rig, std::int64_t now_ns)
    : FamilySim(config, std::move(pty), rig, now_ns), autopilot_(autopilot) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%s-%llu", autopilot == Autopilot::kArduPilot ? "AP" : "PX4",
                static_cast<unsigned long long>(config.seed));
  serial_ = buf;
  const int n = std::clamp(config.imus, 1, 3);
  std::mt19937_64 rng(family_seed(config.seed, 7) ^ 0x6F6C64ULL);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  for (int i = 0; i < n; ++i) {
    imus_.emplace_back(family_truth(config, i, serial_ + "-imu" + std::to_string(i)), config,
                       family_seed(config.seed, i) ^ 0x6E6F697365ULL);
    // The old calibration: the diagonal part of the truth in the board's raw m/s², 1 % and
    // 0.05 m/s² off, as a calibration done long ago on another bench would be.
    const double unit = kStandardGravity / imus_.back().counts_per_g();
    const Eigen::Matrix3d k = imus_.back().matrix_per_unit(unit, 1.0);
    const Eigen::Vector3d b = imus_.back().bias_units(unit);
    for (int a = 0; a < 3; ++a) {
      defaults_.push_back({offset_name(i, a), b[a] + 0.05 * u(rng), false, false});
    }
    for (int a = 0; a < 3; ++a) defaults_.push_back({scale_name(i, a), k(a, a) * (1.0 + 0.01 * u(rng)), false, false});
    const double id = 2753028 + 256 * i;  // a DEVID-style sensor id
    if (autopilot == Autopilot::kArduPilot) {
      defaults_.push_back({i == 0 ? "INS_ACC_ID" : "INS_ACC" + std::to_string(i + 1) + "_ID", id, true, true});
    } else {
      const std::string p = "CAL_ACC" + std::to_string(i) + "_";
      defaults_.push_back({p + "ID", id, true, false});
      defaults_.push_back({p + "PRIO", 50, true, false});
      defaults_.push_back({p + "ROT", -1, true, false});
    }
  }
  if (autopilot == Autopilot::kArduPilot) {
    defaults_.push_back({"SYSID_THISMAV", 1, true, false});
    defaults_.push_back({"INS_ACCEL_FILTER", 20, true, false});
  } else {
    defaults_.push_back({"MAV_SYS_ID", 1, true, false});
    defaults_.push_back({"SYS_AUTOSTART", 4001, true, false});
  }
  load_params();
  next_heartbeat_ns_ = now_ns;
}

std::string MavlinkSim::offset_name(int imu, int axis) const {
  if (autopilot_ == Autopilot::kArduPilot) {
    return std::string(imu == 0 ? "INS_ACC" : "INS_ACC" + std::to_string(imu + 1)) + "OFFS_" + kAxes[axis];
  }
  return "CAL_ACC" + std::to_string(imu) + "_" + kAxes[axis] + "OFF";
}

std::string MavlinkSim::scale_name(int imu, int axis) const {
  if (autopilot_ == Autopilot::kArduPilot) {
    return std::string(imu == 0 ? "INS_ACC" : "INS_ACC" + std::to_string(imu + 1)) + "SCAL_" + kAxes[axis];
  }
  return "CAL_ACC" + std::to_string(imu) + "_" + kAxes[axis] + "SCALE";
}

void MavlinkSim::load_params() {
  params_ = defaults_;
  if (auto j = store_.load(); j && j->contains("params") && (*j)["params"].is_object()) {
    for (auto& p : params_) {
      const auto& v = (*j)["params"];
      if (v.contains(p.name) && v[p.name].is_number()) p.value = v[p.name].get<double>();
    }
  } else {
    persist();
  }
  streams_.clear();
  const int n = static_cast<int>(imus_.size());
  for (int i = 0; i < n; ++i) {
    if (autopilot_ == Autopilot::kArduPilot) {
      streams_.push_back({i == 0 ? 27U : (i == 1 ? 116U : 129U), i, 0, 0});
    } else {
      streams_.push_back({105U, i, 0, 0});
    }
  }
  autosave_at_ns_ = 0;
  seq_ = 0;
}

nlohmann::json MavlinkSim::persisted() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& p : params_) j[p.name] = p.value;
  return {{"params", j}};
}

void MavlinkSim::persist() {
  (void)store_.store(persisted());
}

void MavlinkSim::on_reset(std::int64_t now_ns) {
  load_params();
  next_heartbeat_ns_ = now_ns;
}

MavlinkSim::Param* MavlinkSim::find(const std::string& name) {
  for (auto& p : params_) {
    if (p.name == name) return &p;
  }
  return nullptr;
}

double MavlinkSim::param(const std::string& name) const {
  for (const auto& p : params_) {
    if (p.name == name) return p.value;
  }
  return 0.0;
}

float MavlinkSim::wire_value(const Param& p) const {
  if (p.is_int && autopilot_ == Autopilot::kPx4) {
    return std::bit_cast<float>(static_cast<std::int32_t>(std::lround(p.value)));
  }
  return static_cast<float>(p.value);
}

void MavlinkSim::send_msg(std::uint32_t msgid, std::vector<std::uint8_t> payload, bool reply, bool droppable) {
  const auto f = mav::write_v2(seq_++, kSysId, kCompId, msgid, std::move(payload));
  if (reply) {
    send_reply(f);
  } else {
    send(f, droppable);
  }
}

void MavlinkSim::send_param(std::size_t index, bool reply) {
  const Param& p = params_[index];
  mav::Writer w;
  w.f32(wire_value(p)).u16(static_cast<std::uint16_t>(params_.size())).u16(static_cast<std::uint16_t>(index));
  w.chars(p.name, 16).u8(p.is_int ? 6 : 9);
  send_msg(22, w.take(), reply);
}

void MavlinkSim::send_ack(std::uint16_t command, std::uint8_t result) {
  mav::Writer w;
  w.u16(command).u8(result).u8(0).u32(0).u8(gcs_sysid_).u8(gcs_compid_);
  send_msg(77, w.take(), true);
}

void MavlinkSim::send_text(const std::string& text) {
  mav::Writer w;
  w.u8(4).chars(text, 50).u16(0).u8(0);
  send_msg(253, w.take(), false);
}

void MavlinkSim::on_param_set(const mav::Packet& p, std::int64_t now_ns) {
  // PARAM_SET: value f32, target_system, target_component, param_id[16], param_type.
  if (p.payload[4] != kSysId && p.payload[4] != 0) return;
  const std::string name = mav::rd_chars(p.payload, 6, 16);
  Param* prm = find(name);
  if (!prm) return;  // unknown names get no reply
  const auto index = static_cast<std::size_t>(prm - params_.data());
  ++param_sets_;
  const bool calibration = !prm->is_int;
  if (prm->read_only || (config_.nak_writes && calibration)) {
    ++denied_;
    send_text("Param write denied (" + name + ")");
    send_param(index, true);
    return;
  }
  if (write_triggers_reset(now_ns)) return;
  if (config_.lost_param_echo != 0 && param_sets_ == config_.lost_param_echo) mute_echo_ = name;
  const float raw = mav::rd_f32(p.payload, 0);
  prm->value = prm->is_int && autopilot_ == Autopilot::kPx4 ? static_cast<double>(std::bit_cast<std::int32_t>(raw))
                                                            : static_cast<double>(raw);
  if (autopilot_ == Autopilot::kArduPilot) {
    persist();  // handle_param_set → vp->save()
  } else {
    autosave_at_ns_ = std::max(now_ns + kAutosaveDelayNs, last_save_ns_ + kAutosaveSpacingNs);
  }
  if (!mute_echo_.empty() && name == mute_echo_) {
    ++echoes_lost_;
    return;
  }
  send_param(index, true);
}

void MavlinkSim::on_command(const mav::Packet& p, std::int64_t now_ns) {
  // COMMAND_LONG: param1..7 f32, command u16, target_system, target_component, confirmation.
  if (p.payload[30] != kSysId && p.payload[30] != 0) return;
  const std::uint16_t cmd = mav::rd_u16(p.payload, 28);
  const float p1 = mav::rd_f32(p.payload, 0);
  const float p2 = mav::rd_f32(p.payload, 4);
  if (cmd == 511) {
    const auto msgid = static_cast<std::uint32_t>(std::lround(p1));
    bool known = false;
    for (auto& s : streams_) {  // PX4: every instance's HIGHRES_IMU
      if (s.msgid != msgid) continue;
      s.interval_ns = p2 <= 0.0f ? 0 : std::max<std::int64_t>(kMinIntervalNs, static_cast<std::int64_t>(p2) * 1000);
      s.next_ns = now_ns;
      known = true;
    }
    send_ack(cmd, known ? 0 : 3);  // MAV_RESULT_ACCEPTED / UNSUPPORTED
  } else if (cmd == 245) {
    if (std::lround(p1) == 1) {
      persist();
      last_save_ns_ = now_ns;
      autosave_at_ns_ = 0;
    } else if (std::lround(p1) == 0) {
      load_params();
    }
    send_ack(cmd, 0);
  } else if (cmd == 246 && std::lround(p1) == 1) {
    ++reboots_requested_;
    send_ack(cmd, 0);
    start_reset(now_ns, false);
  } else {
    send_ack(cmd, 3);
  }
}

void MavlinkSim::on_packet(const mav::Packet& p, std::int64_t now_ns) {
  if (p.msgid == 0) return;  // the ground station's heartbeat
  gcs_sysid_ = p.sysid;
  gcs_compid_ = p.compid;
  switch (p.msgid) {
    case 20: {  // PARAM_REQUEST_READ: param_index i16, target_system, target_component, param_id[16]
      if (p.payload[2] != kSysId && p.payload[2] != 0) return;
      const auto index = static_cast<std::int16_t>(mav::rd_u16(p.payload, 0));
      if (index >= 0) {
        if (static_cast<std::size_t>(index) < params_.size()) send_param(static_cast<std::size_t>(index), true);
      } else if (Param* prm = find(mav::rd_chars(p.payload, 4, 16))) {
        send_param(static_cast<std::size_t>(prm - params_.data()), true);
      }
      return;
    }
    case 21:
      if (p.payload[0] != kSysId && p.payload[0] != 0) return;
      for (std::size_t i = 0; i < params_.size(); ++i) send_param(i, true);
      return;
    case 23:
      on_param_set(p, now_ns);
      return;
    case 76:
      on_command(p, now_ns);
      return;
    default:
      return;
  }
}

void MavlinkSim::handle_bytes(std::span<const std::uint8_t> bytes, std::int64_t now_ns) {
  rx_.feed(bytes, [&](const mav::Packet& p) {
    if (!rebooting()) on_packet(p, now_ns);
  });
}

void MavlinkSim::emit_imu(Stream& s, std::int64_t t_ns) {
  ImuChannel& imu = imus_[static_cast<std::size_t>(s.imu)];
  const double rate = 1e9 / static_cast<double>(s.interval_ns);
  const RawReading r = imu.read(rig_, rig_time(t_ns), rate);
  const double unit = kStandardGravity / imu.counts_per_g();
  std::array<double, 3> a{};
  for (int i = 0; i < 3; ++i) {
    const double raw = r.accel[static_cast<std::size_t>(i)] * unit;
    a[static_cast<std::size_t>(i)] = (raw - param(offset_name(s.imu, i))) * param(scale_name(s.imu, i));
  }
  std::array<double, 3> w{};  // rad/s
  for (int i = 0; i < 3; ++i)
    w[static_cast<std::size_t>(i)] = r.gyro[static_cast<std::size_t>(i)] / 16.4 * std::numbers::pi / 180.0;
  const auto t_us = static_cast<std::uint64_t>((t_ns - power_on_ns_) / 1000);
  mav::Writer m;
  if (s.msgid == 105) {  // HIGHRES_IMU
    m.u64(t_us);
    for (double x : a) m.f32(static_cast<float>(x));
    for (double x : w) m.f32(static_cast<float>(x));
    for (int i = 0; i < 3; ++i) m.f32(0.0f);
    m.f32(1013.25f).f32(0.0f).f32(0.0f).f32(25.0f).u16(0x103F).u8(static_cast<std::uint8_t>(s.imu));
  } else {
    if (s.msgid == 27) {
      m.u64(t_us);
    } else {
      m.u32(static_cast<std::uint32_t>(t_us / 1000));
    }
    for (double x : a) m.i16(saturate_i16(x * 1000.0 / kStandardGravity));
    for (double x : w) m.i16(saturate_i16(x * 1000.0));
    for (int i = 0; i < 3; ++i) m.i16(0);
    if (s.msgid == 27) m.u8(static_cast<std::uint8_t>(s.imu));
    m.i16(2500);
  }
  ++imu_messages_;
  send_msg(s.msgid, m.take(), false, true);
}

void MavlinkSim::tick(std::int64_t now_ns) {
  while (now_ns >= next_heartbeat_ns_) {
    mav::Writer w;
    const bool ap = autopilot_ == Autopilot::kArduPilot;
    w.u32(0).u8(2).u8(ap ? 3 : 12).u8(ap ? 0x51 : 0x41).u8(3).u8(3);
    send_msg(0, w.take(), false);
    next_heartbeat_ns_ += kHeartbeatNs;
  }
  if (autosave_at_ns_ != 0 && now_ns >= autosave_at_ns_) {
    persist();
    last_save_ns_ = now_ns;
    autosave_at_ns_ = 0;
  }
  for (auto& s : streams_) {
    if (s.interval_ns == 0) continue;
    while (s.next_ns <= now_ns) {
      emit_imu(s, s.next_ns);
      s.next_ns += s.interval_ns;
    }
  }
}

std::int64_t MavlinkSim::deadline_ns() const {
  std::int64_t d = next_heartbeat_ns_;
  if (autosave_at_ns_ != 0) d = std::min(d, autosave_at_ns_);
  for (const auto& s : streams_) {
    if (s.interval_ns != 0) d = std::min(d, s.next_ns);
  }
  return d;
}

nlohmann::json MavlinkSim::truth_json() const {
  nlohmann::json arr = nlohmann::json::array();
  for (std::size_t i = 0; i < imus_.size(); ++i) {
    nlohmann::json j = truth_to_json(imus_[i].truth(), false);
    nlohmann::json old = nlohmann::json::object();
    for (const auto& p : defaults_) {
      for (int a = 0; a < 3; ++a) {
        if (p.name == offset_name(static_cast<int>(i), a) || p.name == scale_name(static_cast<int>(i), a)) {
          old[p.name] = p.value;
        }
      }
    }
    j["family"] = {{"name", autopilot_ == Autopilot::kArduPilot ? "mavlink-ardupilot" : "mavlink-px4"},
                   {"imu", i},
                   {"raw_unit", "m/s^2"},
                   {"counts_per_raw_unit", imus_[i].counts_per_g() / kStandardGravity},
                   {"model", "a = (raw - offset) * scale, raw = counts / counts_per_raw_unit"},
                   {"old_calibration", old}};
    arr.push_back(std::move(j));
  }
  return arr.size() == 1 ? arr[0] : arr;
}

nlohmann::json MavlinkSim::family_stats() const {
  return {{"param_sets", param_sets_},         {"denied", denied_},
          {"imu_messages", imu_messages_},     {"reboots_requested", reboots_requested_},
          {"param_echoes_lost", echoes_lost_}, {"crc_errors", rx_.crc_errors()}};
}

}  // namespace calib::mock::families
