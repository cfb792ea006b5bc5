// SPDX-License-Identifier: MIT
// Simulated Pixhawk-class flight controller running ArduPilot or PX4 (device-protocols §3),
// with 1..3 IMUs (--imus). HEARTBEAT at 1 Hz (autopilot 3 / 12, disarmed). IMU messages
// only on request (COMMAND_LONG SET_MESSAGE_INTERVAL): ArduPilot RAW_IMU (IMU 1, mG),
// SCALED_IMU2/3 (IMUs 2/3, mG); PX4 HIGHRES_IMU (m/s², id = instance). Both apply their own
// calibration a = (raw − offset)∘scale from the parameters, which start at an old,
// imperfect calibration. Parameters: PARAM_REQUEST_LIST/READ → PARAM_VALUE; PARAM_SET →
// PARAM_VALUE echo of the stored value. ArduPilot persists every PARAM_SET at once and
// denies writes to the read-only INS_ACC*_ID (STATUSTEXT + echo of the old value); PX4
// autosaves ≥300 ms after a set, at most once per 2 s, and saves at once on
// MAV_CMD_PREFLIGHT_STORAGE(1). MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN(1) reboots. Unknown
// parameter names get no reply. PX4 integer parameters travel bytewise in the float.
// --lost-param-echo N: from the N-th PARAM_SET on, every set of that parameter is applied
// but its PARAM_VALUE echo is lost (reads of it are still answered): a link that drops the
// echo the host waits for.
#pragma once

#include <map>

#include "families/family_sim.hpp"
#include "families/mavlink_sim_wire.hpp"

namespace calib::mock::families {

enum class Autopilot { kArduPilot, kPx4 };

class MavlinkSim final : public FamilySim {
 public:
  MavlinkSim(Autopilot autopilot, const FamilyConfig& config, std::unique_ptr<PtyEndpoint> pty, const Rig& rig,
             std::int64_t now_ns);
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
  struct Param {
    std::string name;
    double value = 0.0;
    bool is_int = false;
    bool read_only = false;
  };
  struct Stream {
    std::uint32_t msgid = 0;
    int imu = 0;
    std::int64_t interval_ns = 0;  // 0: off
    std::int64_t next_ns = 0;
  };
  void on_packet(const mav::Packet& p, std::int64_t now_ns);
  void on_param_set(const mav::Packet& p, std::int64_t now_ns);
  void on_command(const mav::Packet& p, std::int64_t now_ns);
  void send_msg(std::uint32_t msgid, std::vector<std::uint8_t> payload, bool reply, bool droppable = false);
  void send_param(std::size_t index, bool reply);
  void send_ack(std::uint16_t command, std::uint8_t result);
  void send_text(const std::string& text);
  void emit_imu(Stream& s, std::int64_t t_ns);
  float wire_value(const Param& p) const;
  Param* find(const std::string& name);
  double param(const std::string& name) const;
  std::string offset_name(int imu, int axis) const;
  std::string scale_name(int imu, int axis) const;
  void load_params();
  nlohmann::json persisted() const;
  void persist();

  Autopilot autopilot_;
  std::string serial_;
  std::vector<ImuChannel> imus_;
  std::vector<Param> defaults_;
  std::vector<Param> params_;
  std::vector<Stream> streams_;
  mav::Receiver rx_;
  std::uint8_t seq_ = 0;
  std::uint8_t gcs_sysid_ = 255;
  std::uint8_t gcs_compid_ = 190;
  std::int64_t next_heartbeat_ns_ = 0;
  std::int64_t autosave_at_ns_ = 0;  // PX4: 0 = nothing pending
  std::int64_t last_save_ns_ = -(1LL << 62);
  std::uint64_t param_sets_ = 0;
  std::uint64_t denied_ = 0;
  std::uint64_t imu_messages_ = 0;
  std::uint64_t reboots_requested_ = 0;
  std::string mute_echo_;  // --lost-param-echo: the parameter whose set echoes are lost
  std::uint64_t echoes_lost_ = 0;
};

}  // namespace calib::mock::families
