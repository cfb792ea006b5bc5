// SPDX-License-Identifier: MIT
// Simulated x-IMU3: settings, commands and the inertial stream (see ximu3_sim.hpp).
#include "families/ximu3_sim.hpp"

#include <bit>
#include <cctype>
#include <charconv>
#include <cstdio>
#include <cstdlib>
#include <random>

namespace calib::mock::families {
namespace {

constexpr std::int64_t kSamplePeriodNs = 2'500'000;  // 400 Hz
constexpr std::int64_t kApplyDelayNs = 2'000'000'000;
constexpr std::int64_t kSaveDelayNs = 150'000'000;
constexpr std::uint64_t kTemperatureEvery = 400;  // samples: 1 Hz

std::string normalise(std::string_view key) {
  std::string out;
  for (unsigned char c : key) {
    if (std::isalnum(c)) out.push_back(static_cast<char>(std::tolower(c)));
  }
  return out;
}

bool same_shape(const nlohmann::json& a, const nlohmann::json& b) {
  if (a.is_array()) {
    if (!b.is_array() || a.size() != b.size()) return false;
    for (const auto& x : b) {
      if (!x.is_number()) return false;
    }
    return true;
  }
  if (a.is_boolean()) return b.is_boolean();
  if (a.is_number()) return b.is_number();
  if (a.is_string()) return b.is_string();
  return false;
}

// A number as the device's float setting holds it, printed with the shortest digits that
// give that float back (so 0.01 stays 0.01).
nlohmann::json as_stored(const nlohmann::json& v) {
  if (v.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& x : v) out.push_back(as_stored(x));
    return out;
  }
  if (v.is_number_float()) {
    char buf[32];
    const auto r = std::to_chars(buf, buf + sizeof buf, static_cast<float>(v.get<double>()));
    return std::strtod(std::string(buf, r.ptr).c_str(), nullptr);
  }
  return v;
}

// Device-side encoders, written from the protocol facts (not the driver's codec).
void append_escaped(std::vector<std::uint8_t>& out, std::uint8_t b) {
  if (b == 0x0A) {
    out.insert(out.end(), {0xDB, 0xDC});
  } else if (b == 0xDB) {
    out.insert(out.end(), {0xDB, 0xDD});
  } else {
    out.push_back(b);
  }
}

}  // namespace

XImu3Sim::XImu3Sim(const FamilyConfig& config, std::uint64_t lost_echoes_at_write, std::unique_ptr<PtyEndpoint> pty,
                   const Rig& rig, std::int64_t now_ns)
    : FamilySim(config, std::move(pty), rig, now_ns),
      serial_([&] {
        char buf[16];
        std::snprintf(buf, sizeof buf, "%08X", static_cast<unsigned>(family_seed(config.seed, 0) & 0xFFFFFFFFU));
        return std::string(buf);
      }()),
      imu_(family_truth(config, 0, serial_), config, family_seed(config.seed, 0) ^ 0x6E6F697365ULL),
      lost_echoes_at_write_(lost_echoes_at_write) {
  // Factory calibration: the truth as K'·(u − b') in g, decomposed into M·diag(s), with the
  // small residual errors of a factory calibration.
  const double c = imu_.counts_per_g();
  const Eigen::Matrix3d k = imu_.matrix_per_unit(1.0 / c, 1.0 / config.g_mps2);
  const Eigen::Vector3d b = imu_.bias_units(1.0 / c);
  std::mt19937_64 rng(family_seed(config.seed, 0) ^ 0x666163746F7279ULL);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Eigen::Vector3d s = k.diagonal();
  const Eigen::Matrix3d m = k * s.cwiseInverse().asDiagonal();
  for (int i = 0; i < 3; ++i) s[i] *= 1.0 + 0.002 * u(rng);
  Eigen::Vector3d off = b;
  for (int i = 0; i < 3; ++i) off[i] += 0.003 * u(rng);
  nlohmann::json mis = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) {
    for (int col = 0; col < 3; ++col) mis.push_back(m(r, col));
  }
  auto vec = [](const Eigen::Vector3d& v) { return nlohmann::json{v.x(), v.y(), v.z()}; };
  defaults_ = {
      {"device_name", "x-IMU3", false},
      {"serial_number", serial_, true},
      {"firmware_version", "v1.9.6-sim", true},
      {"calibration_date", "2026-01-01", true},
      {"accelerometer_misalignment", mis, true},
      {"accelerometer_sensitivity", vec(s), true},
      {"accelerometer_offset", vec(off), true},
      {"gyroscope_misalignment", {1, 0, 0, 0, 1, 0, 0, 0, 1}, true},
      {"gyroscope_sensitivity", {1, 1, 1}, true},
      {"gyroscope_offset", {0, 0, 0}, true},
      {"axes_alignment", 0, false},
      {"binary_mode_enabled", true, false},
      {"usb_data_messages_enabled", true, false},
      {"inertial_message_rate_divisor", 8, false},
      {"temperature_message_rate_divisor", 1, false},
      {"gyroscope_offset_correction_enabled", true, false},
  };
  for (auto& d : defaults_) d.value = as_stored(d.value);
  load_persisted();
}

void XImu3Sim::load_persisted() {
  settings_ = defaults_;
  if (auto j = store_.load()) {
    for (auto& s : settings_) {
      if (j->contains(s.key) && same_shape(s.value, (*j)[s.key])) s.value = (*j)[s.key];
    }
  } else {
    (void)store_.store(persisted());  // a new device leaves the factory saved
  }
  applied_.clear();
  for (const auto& s : settings_) applied_[s.key] = s.value;
  factory_mode_ = false;
  apply_at_ns_ = 0;
  save_ack_at_ns_ = 0;
  sample_index_ = 0;
  in_mean_ = 0;
  sum_accel_.setZero();
  sum_gyro_.setZero();
}

nlohmann::json XImu3Sim::persisted() const {
  nlohmann::json j = nlohmann::json::object();
  for (const auto& s : settings_) j[s.key] = s.value;
  return j;
}

void XImu3Sim::on_reset(std::int64_t) {
  load_persisted();
}

XImu3Sim::Setting* XImu3Sim::find(const std::string& raw_key) {
  const std::string n = normalise(raw_key);
  for (auto& s : settings_) {
    if (normalise(s.key) == n) return &s;
  }
  return nullptr;
}

void XImu3Sim::reply(const std::string& key, const nlohmann::json& value) {
  nlohmann::json j = nlohmann::json::object();
  j[key] = value;
  std::string text = j.dump() + "\n";
  send_reply(std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
}

bool XImu3Sim::echo_lost() const noexcept {
  return lost_echoes_at_write_ != 0 && (writes_ == lost_echoes_at_write_ || writes_ == lost_echoes_at_write_ + 1);
}

void XImu3Sim::reply_error(const std::string& key, const std::string& text) {
  ++errors_;
  reply(key, {{"error", text}});
}

void XImu3Sim::command(const std::string& text, std::int64_t now_ns) {
  ++commands_;
  const auto j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object() || j.size() != 1) {
    ++errors_;
    const std::string e = "{\"error\":\"Unable to parse JSON\"}\n";
    send_reply(std::span(reinterpret_cast<const std::uint8_t*>(e.data()), e.size()));
    return;
  }
  const std::string key = j.begin().key();
  const nlohmann::json& value = j.begin().value();
  const std::string n = normalise(key);
  if (n == "ping") {
    reply(key, {{"interface", "USB"}, {"name", applied_["device_name"]}, {"sn", serial_}});
  } else if (n == "apply") {
    for (const auto& s : settings_) applied_[s.key] = s.value;
    apply_at_ns_ = 0;
    reply(key, nullptr);
  } else if (n == "save") {
    if (write_triggers_reset(now_ns)) return;
    save_ack_at_ns_ = now_ns + kSaveDelayNs;
    save_key_ = key;
    save_echo_lost_ = echo_lost();
  } else if (n == "default") {
    for (auto& s : settings_) {
      if (!s.read_only) {
        for (const auto& d : defaults_) {
          if (d.key == s.key) s.value = d.value;
        }
      }
    }
    apply_at_ns_ = now_ns + kApplyDelayNs;
    reply(key, nullptr);
  } else if (n == "factory") {
    factory_mode_ = true;
    reply(key, nullptr);
  } else if (n == "erase" && !factory_mode_) {
    reply_error(key, "Factory mode required");
  } else if (n == "time" || n == "blink" || n == "strobe" || n == "colour" || n == "initialise" || n == "heading" ||
             n == "note" || n == "start" || n == "stop" || n == "accessory" || n == "test" || n == "erase") {
    reply(key, value.is_null() ? nlohmann::json(nullptr) : value);
  } else if (Setting* s = find(key)) {
    if (value.is_null()) {
      reply(key, s->value);
      return;
    }
    if (s->read_only && !factory_mode_) return reply_error(key, "Read-only");
    if (!same_shape(s->value, value)) return reply_error(key, "Invalid value");
    if (config_.nak_writes && s->key.starts_with("accelerometer_")) return reply_error(key, "Write failed");
    if (write_triggers_reset(now_ns)) return;
    s->value = as_stored(value);
    apply_at_ns_ = now_ns + kApplyDelayNs;
    if (echo_lost()) {
      ++echoes_lost_;
      return;
    }
    reply(key, s->value);
  } else {
    reply_error(key, "Unknown command");
  }
}

void XImu3Sim::handle_bytes(std::span<const std::uint8_t> bytes, std::int64_t now_ns) {
  for (std::uint8_t b : bytes) {
    if (rebooting()) return;
    if (b != 0x0A) {
      if (line_.size() < 4096) line_.push_back(b);
      continue;
    }
    std::string text(line_.begin(), line_.end());
    line_.clear();
    while (!text.empty() && text.back() == '\r') text.pop_back();
    if (!text.empty()) command(text, now_ns);
  }
}

void XImu3Sim::emit(char id, std::uint64_t t_us, const std::vector<float>& args) {
  std::vector<std::uint8_t> out;
  if (applied_["binary_mode_enabled"].get<bool>()) {
    append_escaped(out, static_cast<std::uint8_t>(0x80 + id));
    for (int i = 0; i < 8; ++i) append_escaped(out, static_cast<std::uint8_t>(t_us >> (8 * i)));
    for (float f : args) {
      const auto bits = std::bit_cast<std::uint32_t>(f);
      for (int i = 0; i < 4; ++i) append_escaped(out, static_cast<std::uint8_t>(bits >> (8 * i)));
    }
    out.push_back(0x0A);
  } else {
    std::string s = std::string(1, id) + "," + std::to_string(t_us);
    char buf[32];
    for (float f : args) {
      std::snprintf(buf, sizeof buf, ",%.4f", static_cast<double>(f));
      s += buf;
    }
    s += "\n";
    out.assign(s.begin(), s.end());
  }
  send(out, true);
}

void XImu3Sim::emit_inertial(std::uint64_t t_us) {
  const double n = static_cast<double>(in_mean_);
  const Eigen::Vector3d u = sum_accel_ / n / imu_.counts_per_g();  // raw, g
  const Eigen::Vector3d w = sum_gyro_ / n / 16.4;                  // deg/s
  Eigen::Matrix3d m;
  const auto& mis = applied_["accelerometer_misalignment"];
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = mis[static_cast<std::size_t>(3 * r + c)].get<double>();
  }
  Eigen::Vector3d s, b;
  for (int i = 0; i < 3; ++i) {
    s[i] = applied_["accelerometer_sensitivity"][static_cast<std::size_t>(i)].get<double>();
    b[i] = applied_["accelerometer_offset"][static_cast<std::size_t>(i)].get<double>();
  }
  const Eigen::Vector3d a = m * s.asDiagonal() * (u - b);
  emit('I', t_us,
       {static_cast<float>(w.x()), static_cast<float>(w.y()), static_cast<float>(w.z()), static_cast<float>(a.x()),
        static_cast<float>(a.y()), static_cast<float>(a.z())});
  ++inertial_sent_;
}

void XImu3Sim::tick(std::int64_t now_ns) {
  if (apply_at_ns_ != 0 && now_ns >= apply_at_ns_) {
    for (const auto& s : settings_) applied_[s.key] = s.value;
    apply_at_ns_ = 0;
  }
  if (save_ack_at_ns_ != 0 && now_ns >= save_ack_at_ns_) {
    save_ack_at_ns_ = 0;
    if (!store_.store(persisted())) {
      reply_error(save_key_, "Unable to save");
    } else if (save_echo_lost_) {
      ++echoes_lost_;
    } else {
      reply(save_key_, nullptr);
    }
  }
  const bool data = applied_["usb_data_messages_enabled"].get<bool>();
  const auto divisor = std::max<std::int64_t>(1, applied_["inertial_message_rate_divisor"].get<std::int64_t>());
  while (power_on_ns_ + static_cast<std::int64_t>(sample_index_ + 1) * kSamplePeriodNs <= now_ns) {
    ++sample_index_;
    const std::int64_t t_ns = power_on_ns_ + static_cast<std::int64_t>(sample_index_) * kSamplePeriodNs;
    const std::uint64_t t_us = sample_index_ * static_cast<std::uint64_t>(kSamplePeriodNs / 1000);
    const RawReading r = imu_.read(rig_, rig_time(t_ns), 400.0);
    for (int i = 0; i < 3; ++i) {
      sum_accel_[i] += r.accel[static_cast<std::size_t>(i)];
      sum_gyro_[i] += r.gyro[static_cast<std::size_t>(i)];
    }
    if (++in_mean_ >= static_cast<std::uint64_t>(divisor)) {
      if (data) emit_inertial(t_us);
      in_mean_ = 0;
      sum_accel_.setZero();
      sum_gyro_.setZero();
    }
    if (data && applied_["temperature_message_rate_divisor"].get<std::int64_t>() > 0 &&
        sample_index_ % kTemperatureEvery == 0) {
      emit('T', t_us, {25.0f});
    }
  }
}

std::int64_t XImu3Sim::deadline_ns() const {
  std::int64_t d = power_on_ns_ + static_cast<std::int64_t>(sample_index_ + 1) * kSamplePeriodNs;
  if (apply_at_ns_ != 0) d = std::min(d, apply_at_ns_);
  if (save_ack_at_ns_ != 0) d = std::min(d, save_ack_at_ns_);
  return d;
}

nlohmann::json XImu3Sim::truth_json() const {
  nlohmann::json j = truth_to_json(imu_.truth(), false);
  nlohmann::json factory = nlohmann::json::object();
  for (const auto& d : defaults_) {
    if (d.key.starts_with("accelerometer_")) factory[d.key] = d.value;
  }
  j["family"] = {{"name", "x-imu3"},
                 {"raw_unit", "g"},
                 {"counts_per_raw_unit", imu_.counts_per_g()},
                 {"model", "i_c = M*diag(s)*(u - b), u = counts / counts_per_raw_unit"},
                 {"factory_calibration", factory}};
  return j;
}

nlohmann::json XImu3Sim::family_stats() const {
  return {{"commands", commands_},         {"errors", errors_},           {"inertial_sent", inertial_sent_},
          {"factory_mode", factory_mode_}, {"echoes_lost", echoes_lost_}, {"saves", store_.saves()}};
}

}  // namespace calib::mock::families
