// SPDX-License-Identifier: MIT
// Simulated WitMotion IMU: registers, unlock window, streaming (see witmotion_sim.hpp).
#include "families/witmotion_sim.hpp"

#include <cmath>
#include <cstdio>
#include <numbers>
#include <random>

namespace calib::mock::families {
namespace {

constexpr std::int64_t kUnlockNs = 10'000'000'000;
constexpr std::uint16_t kVersion = 0x5B24;

double rate_of(std::uint16_t code) {
  switch (code) {
    case 1:
      return 0.2;
    case 2:
      return 0.5;
    case 3:
      return 1.0;
    case 4:
      return 2.0;
    case 5:
      return 5.0;
    case 6:
      return 10.0;
    case 7:
      return 20.0;
    case 8:
      return 50.0;
    case 9:
      return 100.0;
    case 0x0B:
      return 200.0;
    default:
      return 0.0;  // 0x0C once, 0x0D none, others unknown: no stream
  }
}

}  // namespace

WitMotionSim::WitMotionSim(const FamilyConfig& config, const WitMotionModel& model, std::unique_ptr<PtyEndpoint> pty,
                           const Rig& rig, std::int64_t now_ns)
    : FamilySim(config, std::move(pty), rig, now_ns),
      serial_("WT901-" + std::to_string(config.seed)),
      model_(model),
      imu_(family_truth(config, 0, serial_), config, family_seed(config.seed, 0) ^ 0x6E6F697365ULL) {
  factory_[0x02] = 0x000E;  // RSW: accel, gyro, angle
  factory_[0x03] = 6;       // RRATE: 10 Hz
  factory_[0x04] = 2;       // BAUD: 9600
  factory_[0x21] = 3;       // ACCRANGE: 16 g
  factory_[0x2E] = kVersion;
  factory_[0x2F] = 0x0001;
  // An earlier on-device calibration left offsets: the truth's bias to within ~20 LSB.
  std::mt19937_64 rng(family_seed(config.seed, 0) ^ 0x77697400ULL);
  std::uniform_real_distribution<double> u(-20.0, 20.0);
  const Eigen::Vector3d b = imu_.truth().bias;
  for (std::size_t i = 0; i < 3; ++i) {
    const double reg = model_.initial_offsets ? (*model_.initial_offsets)[i]
                                              : b[static_cast<Eigen::Index>(i)] / model_.offset_lsb_counts[i] + u(rng);
    factory_[0x05 + i] = static_cast<std::uint16_t>(saturate_i16(reg));
  }
  load_registers();
}

void WitMotionSim::load_registers() {
  regs_ = factory_;
  if (auto j = store_.load(); j && j->contains("registers") && (*j)["registers"].is_object()) {
    for (const auto& [k, v] : (*j)["registers"].items()) {
      const int reg = std::stoi(k, nullptr, 16);
      if (reg >= 0 && reg < 256 && v.is_number_integer()) regs_[static_cast<std::size_t>(reg)] = v.get<std::uint16_t>();
    }
  } else {
    (void)store_.store(persisted());
  }
  regs_[0x2E] = kVersion;  // read-only
  const double hz = rate_of(regs_[0x03]);
  period_ns_ = hz > 0.0 ? static_cast<std::int64_t>(1e9 / hz) : 0;
  unlocked_until_ns_ = 0;
  index_ = 0;
  cmd_.clear();
}

nlohmann::json WitMotionSim::persisted() const {
  nlohmann::json r = nlohmann::json::object();
  for (std::size_t i = 0; i < regs_.size(); ++i) {
    if (regs_[i] != 0) {
      char k[8];
      std::snprintf(k, sizeof k, "%02zX", i);
      r[k] = regs_[i];
    }
  }
  return {{"registers", r}};
}

void WitMotionSim::on_reset(std::int64_t) {
  load_registers();
}

void WitMotionSim::packet(std::uint8_t type, std::array<std::int16_t, 4> words, bool reply) {
  std::array<std::uint8_t, 11> p{0x55, type};
  for (std::size_t i = 0; i < 4; ++i) {
    p[2 + 2 * i] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(words[i]) & 0xFF);
    p[3 + 2 * i] = static_cast<std::uint8_t>(static_cast<std::uint16_t>(words[i]) >> 8);
  }
  unsigned sum = 0;
  for (std::size_t i = 0; i < 10; ++i) sum += p[i];
  p[10] = static_cast<std::uint8_t>(sum & 0xFF);
  if (reply) {
    send_reply(p);
  } else {
    send(p, true);
  }
}

void WitMotionSim::command(std::uint8_t reg, std::uint16_t value, std::int64_t now_ns) {
  if (reg == 0x27) {  // READADDR: 4 registers from `value`
    ++reads_;
    std::array<std::int16_t, 4> w{};
    for (std::size_t i = 0; i < 4; ++i) w[i] = static_cast<std::int16_t>(regs_[(value + i) & 0xFF]);
    packet(0x5F, w, true);
    return;
  }
  if (reg == 0x69) {
    if (value == 0xB588) unlocked_until_ns_ = now_ns + kUnlockNs;
    return;
  }
  if (now_ns >= unlocked_until_ns_) {
    ++writes_ignored_;  // locked: no ACK, no effect
    return;
  }
  const bool offset = reg >= 0x05 && reg <= 0x07;
  if (config_.nak_writes && offset) {
    ++writes_ignored_;
    return;
  }
  if (offset && ++offset_writes_ == model_.lose_offset_write) {
    ++writes_lost_;  // as if the bytes never arrived
    return;
  }
  if (write_triggers_reset(now_ns)) return;
  if (reg == 0x00) {
    if (value == 0x0000) {
      (void)store_.store(persisted());
    } else if (value == 0x00FF) {
      start_reset(now_ns, false);
    } else if (value == 0x0001) {
      regs_ = factory_;
    }
    return;
  }
  if (reg == 0x2E) return;  // VERSION is read-only
  regs_[reg] = value;
}

void WitMotionSim::handle_bytes(std::span<const std::uint8_t> bytes, std::int64_t now_ns) {
  for (std::uint8_t b : bytes) {
    if (rebooting()) return;
    cmd_.push_back(b);
    // Hunt for FF AA: drop bytes until the buffer starts with it.
    while (!cmd_.empty() && cmd_[0] != 0xFF) cmd_.erase(cmd_.begin());
    if (cmd_.size() >= 2 && cmd_[1] != 0xAA) {
      cmd_.erase(cmd_.begin());
      continue;
    }
    if (cmd_.size() == 5) {
      command(cmd_[2], static_cast<std::uint16_t>(cmd_[3] | (cmd_[4] << 8)), now_ns);
      cmd_.clear();
    }
  }
}

void WitMotionSim::emit(std::int64_t t_ns) {
  const double rate = 1e9 / static_cast<double>(period_ns_);
  const RawReading r = imu_.read(rig_, rig_time(t_ns), rate);
  const std::uint16_t rsw = regs_[0x02];
  std::array<std::int16_t, 3> a{};
  for (std::size_t i = 0; i < 3; ++i) {
    const double off = static_cast<std::int16_t>(regs_[0x05 + i]) * model_.offset_lsb_counts[i];
    a[i] = saturate_i16(r.accel[i] - off);
  }
  if (rsw & 0x02) packet(0x51, {a[0], a[1], a[2], 2526}, false);
  if (rsw & 0x04) {
    std::array<std::int16_t, 4> g{};
    for (std::size_t i = 0; i < 3; ++i) g[i] = saturate_i16(r.gyro[i] / 16.4 / 2000.0 * 32768.0);
    g[3] = 2526;
    packet(0x52, g, false);
  }
  if (rsw & 0x08) {
    const double roll = std::atan2(a[1], a[2]) * 180.0 / std::numbers::pi;
    const double pitch = std::atan2(-a[0], std::hypot(a[1], a[2])) * 180.0 / std::numbers::pi;
    packet(0x53,
           {saturate_i16(roll / 180.0 * 32768.0), saturate_i16(pitch / 180.0 * 32768.0), 0,
            static_cast<std::int16_t>(kVersion)},
           false);
  }
  ++groups_sent_;
}

void WitMotionSim::tick(std::int64_t now_ns) {
  if (period_ns_ == 0) return;
  while (power_on_ns_ + static_cast<std::int64_t>(index_ + 1) * period_ns_ <= now_ns) {
    ++index_;
    emit(power_on_ns_ + static_cast<std::int64_t>(index_) * period_ns_);
  }
}

std::int64_t WitMotionSim::deadline_ns() const {
  if (period_ns_ == 0) return INT64_MAX;
  return power_on_ns_ + static_cast<std::int64_t>(index_ + 1) * period_ns_;
}

nlohmann::json WitMotionSim::truth_json() const {
  nlohmann::json j = truth_to_json(imu_.truth(), false);
  j["family"] = {{"name", "witmotion"},
                 {"raw_unit", "counts"},
                 {"counts_per_raw_unit", 1.0},
                 {"model", "output = counts - offset_register * offset_lsb_counts"},
                 {"offset_lsb_counts", model_.offset_lsb_counts[0]},
                 {"offset_lsb_counts_xyz", model_.offset_lsb_counts},
                 {"factory_offsets",
                  {static_cast<std::int16_t>(factory_[5]), static_cast<std::int16_t>(factory_[6]),
                   static_cast<std::int16_t>(factory_[7])}}};
  return j;
}

nlohmann::json WitMotionSim::family_stats() const {
  return {{"writes_ignored", writes_ignored_},
          {"offset_writes_lost", writes_lost_},
          {"register_reads", reads_},
          {"groups_sent", groups_sent_}};
}

}  // namespace calib::mock::families
