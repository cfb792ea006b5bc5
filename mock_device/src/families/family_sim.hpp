// SPDX-License-Identifier: MIT
// Common ground of the third-party device simulators (x-IMU3, ArduPilot, PX4, WitMotion):
// the pty and its bounded output queue, the IMU channels (the shared truth/sensor model
// read at the rig's specific force), the persisted settings file (the device's flash or
// EEPROM, --flash FILE as JSON) and the fault hooks every family offers:
//   lost reply    — a reply/echo is computed and applied but never sent (--lost-reply-rate)
//   refused write — a calibration write is refused the family's way (--nak-writes)
//   reset         — the N-th write resets the device before it is applied or persisted:
//                   unsaved state is lost and the device is silent while it reboots
//                   (--reset-at-write N). A USB device (x-IMU3, a Pixhawk's CDC port)
//                   disconnects: its pty vanishes and a new one is published at --pty when
//                   it comes back, as a re-enumerated /dev/ttyACM would.
// Each family's protocol is written here from docs/device-protocols facts only; nothing
// is shared with the drivers' codecs, so a simulator checks the driver rather than agreeing
// with it by construction.
#pragma once

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "pty_endpoint.hpp"
#include "rig.hpp"
#include "sensor.hpp"
#include "truth_model.hpp"

namespace calib::mock::families {

// The nearest int16, saturated: what a device's 16-bit registers and message fields hold.
inline std::int16_t saturate_i16(double v) {
  return static_cast<std::int16_t>(std::clamp(std::round(v), -32768.0, 32767.0));
}

struct FamilyConfig {
  std::uint64_t seed = 1;
  double counts_per_g = 2048.0;  // of the sensor behind the device's calibration
  double range_g = 16.0;
  double noise_ug_rthz = 150.0;
  double g_mps2 = kStandardGravity;
  int imus = 1;               // IMU instances (MAVLink boards)
  std::string settings_file;  // --flash: the device's persisted settings (JSON)
  std::string pty_link;       // --pty: republished when a USB device re-enumerates
  double lost_reply_rate = 0.0;
  bool nak_writes = false;
  std::uint64_t reset_at_write = 0;   // 0: never
  std::uint64_t lost_param_echo = 0;  // MAVLink: the N-th PARAM_SET's parameter is never echoed again (0: never)
};

// One accelerometer (+ gyro) of the device, read at the rig's motion.
class ImuChannel {
 public:
  ImuChannel(TruthParams truth, const FamilyConfig& config, std::uint64_t noise_seed);
  // Raw counts at rig time t_s, with the noise of a sample at rate_hz.
  RawReading read(const Rig& rig, double t_s, double rate_hz);
  const TruthParams& truth() const noexcept { return sensor_.truth(); }
  double counts_per_g() const noexcept { return counts_per_g_; }
  // The truth expressed as a device-side correction raw_units → g or m/s²: K·(u − b) with
  // u in raw units of unit_per_count (counts → g: 1/counts_per_g).
  Eigen::Matrix3d matrix_per_unit(double unit_per_count, double out_per_mps2) const;
  Eigen::Vector3d bias_units(double unit_per_count) const;

 private:
  Sensor sensor_;
  double counts_per_g_;
  double noise_density_;
  double rate_hz_ = 0.0;
};

// The device's persisted settings: a JSON object written atomically on every save.
class SettingsFile {
 public:
  explicit SettingsFile(std::filesystem::path path) : path_(std::move(path)) {}
  // The stored object, or nullopt (no file / no --flash): the device then uses defaults.
  std::optional<nlohmann::json> load() const;
  Result<void> store(const nlohmann::json& j);
  std::uint64_t saves() const noexcept { return saves_; }

 private:
  std::filesystem::path path_;
  std::uint64_t saves_ = 0;
};

class FamilySim {
 public:
  FamilySim(const FamilyConfig& config, std::unique_ptr<PtyEndpoint> pty, const Rig& rig, std::int64_t now_ns);
  virtual ~FamilySim() = default;
  FamilySim(const FamilySim&) = delete;
  FamilySim& operator=(const FamilySim&) = delete;

  int fd() const noexcept { return pty_ ? pty_->fd() : -1; }  // -1 while disconnected
  const std::string& slave_path() const noexcept { return slave_path_; }
  void on_readable(std::int64_t now_ns);
  void pump(std::int64_t now_ns);
  std::int64_t next_deadline_ns() const;
  bool has_pending_output() const noexcept { return !out_.empty(); }

  virtual std::string serial() const = 0;
  // Truth of every IMU plus the family's own section (factory calibration, register unit).
  virtual nlohmann::json truth_json() const = 0;
  nlohmann::json stats_json() const;

 protected:
  virtual void handle_bytes(std::span<const std::uint8_t> bytes, std::int64_t now_ns) = 0;
  virtual void tick(std::int64_t now_ns) = 0;      // streaming and timers
  virtual std::int64_t deadline_ns() const = 0;    // next tick with work
  virtual void on_reset(std::int64_t now_ns) = 0;  // reload persisted state
  virtual nlohmann::json family_stats() const { return nlohmann::json::object(); }
  // True for USB devices whose port disappears while they reboot.
  virtual bool reenumerates_on_reset() const noexcept { return false; }

  void send(std::span<const std::uint8_t> bytes, bool droppable);
  // A reply that the lost-reply fault may swallow. Returns whether it was sent.
  bool send_reply(std::span<const std::uint8_t> bytes);
  // Counts a write; true when this write is the one the reset fault fires on (the
  // device is then reset and the caller must not apply the write).
  bool write_triggers_reset(std::int64_t now_ns);
  // Starts a reboot: silent for a while, then on_reset(). drop_output: power lost at once.
  void start_reset(std::int64_t now_ns, bool drop_output);
  // A reset has started: the rest of the bytes already read must be ignored too.
  bool rebooting() const noexcept { return reset_pending_; }
  double rig_time(std::int64_t now_ns) const noexcept { return static_cast<double>(now_ns) * 1e-9; }

  FamilyConfig config_;
  const Rig& rig_;
  std::int64_t power_on_ns_;
  SettingsFile store_;  // the device's flash/EEPROM
  std::uint64_t replies_lost_ = 0;
  std::uint64_t writes_ = 0;
  std::uint64_t resets_ = 0;
  std::uint64_t messages_sent_ = 0;

 private:
  std::unique_ptr<PtyEndpoint> pty_;  // null while a USB device is disconnected
  std::string slave_path_;
  std::uint64_t reconnects_ = 0;
  std::vector<std::uint8_t> out_;
  std::mt19937_64 fault_rng_;
  std::int64_t reset_until_ns_ = 0;
  bool reset_pending_ = false;
  std::uint64_t bytes_sent_ = 0;
  std::uint64_t bytes_received_ = 0;
  std::uint64_t dropped_backpressure_ = 0;
};

// The truth of IMU i of a simulated device: generated from the seed like mock_device's own.
TruthParams family_truth(const FamilyConfig& config, int imu, const std::string& serial);
std::uint64_t family_seed(std::uint64_t seed, int i);

}  // namespace calib::mock::families
