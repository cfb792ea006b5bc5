// SPDX-License-Identifier: MIT
// Simulated x-IMU3 (USB CDC), modelled on docs/device-protocols §1 (x-IMU3-Device's
// Ximu3Command.c behaviour): LF-terminated messages; JSON commands whose key matches
// ignoring case and non-alphanumerics and is echoed exactly as received; an error object
// for an unknown key or a read-only key outside factory mode; new settings take effect 2 s
// after the last write or at once on "apply"; "save" writes every setting to EEPROM
// (--flash) and is acknowledged when done (150 ms); "ping" answers with interface, name and
// serial. The inertial sensor samples at 400 Hz; each Inertial message is the mean of the
// last inertial_message_rate_divisor samples, stamped with the last one's µs since power-on,
// factory-calibrated i_c = M·diag(s)·(u − b) with the device's own (applied) settings, in
// binary (stuffed) or ASCII per binary_mode_enabled. Temperature at 1 Hz.
// Settings are float on the device: a written number is stored (and echoed) as float32.
// The calibration keys are read-only until {"factory":null}; factory mode lasts until a reset.
// Faults: the common ones (family_sim.hpp; a reset is a USB disconnect: unsaved writes are
// lost) and lost_echoes_at_write N: the echoes of the N-th write (a setting or "save") and of
// the one after it are not sent, although both take effect (a host retrying once times out).
#pragma once

#include <map>

#include "families/family_sim.hpp"

namespace calib::mock::families {

class XImu3Sim final : public FamilySim {
 public:
  XImu3Sim(const FamilyConfig& config, std::uint64_t lost_echoes_at_write, std::unique_ptr<PtyEndpoint> pty,
           const Rig& rig, std::int64_t now_ns);
  std::string serial() const override { return serial_; }
  nlohmann::json truth_json() const override;

 protected:
  void handle_bytes(std::span<const std::uint8_t> bytes, std::int64_t now_ns) override;
  void tick(std::int64_t now_ns) override;
  std::int64_t deadline_ns() const override;
  void on_reset(std::int64_t now_ns) override;
  nlohmann::json family_stats() const override;
  bool reenumerates_on_reset() const noexcept override { return true; }

 private:
  struct Setting {
    std::string key;  // canonical snake_case
    nlohmann::json value;
    bool read_only = false;
  };
  void command(const std::string& text, std::int64_t now_ns);
  void reply(const std::string& key, const nlohmann::json& value);
  bool echo_lost() const noexcept;  // the write just counted is one whose echo is lost
  void reply_error(const std::string& key, const std::string& text);
  Setting* find(const std::string& raw_key);
  void load_persisted();
  nlohmann::json persisted() const;
  void emit_inertial(std::uint64_t t_us);
  void emit(char id, std::uint64_t t_us, const std::vector<float>& args);

  std::string serial_;
  ImuChannel imu_;
  std::vector<Setting> defaults_;
  std::vector<Setting> settings_;                  // as written
  std::map<std::string, nlohmann::json> applied_;  // in effect (canonical key)
  std::vector<std::uint8_t> line_;
  bool factory_mode_ = false;
  std::int64_t apply_at_ns_ = 0;     // 0: nothing pending
  std::int64_t save_ack_at_ns_ = 0;  // 0: no save in progress
  std::string save_key_;
  bool save_echo_lost_ = false;
  std::uint64_t lost_echoes_at_write_ = 0;
  std::uint64_t echoes_lost_ = 0;
  std::uint64_t sample_index_ = 0;  // 400 Hz samples since power-on
  std::uint64_t in_mean_ = 0;
  Eigen::Vector3d sum_accel_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d sum_gyro_ = Eigen::Vector3d::Zero();
  std::uint64_t commands_ = 0;
  std::uint64_t errors_ = 0;
  std::uint64_t inertial_sent_ = 0;
};

}  // namespace calib::mock::families
