// SPDX-License-Identifier: MIT
// Simulated WitMotion WT901-class serial IMU (device-protocols §2): 11-byte 0x55 packets
// with the 8-bit sum, streamed unasked at the RRATE rate (power-on value; a change needs a
// save and a restart, as the HWT905 datasheet says) for the RSW-selected types (0x51
// accel, 0x52 gyro, 0x53 angle with the version in its 4th word). Commands are 5-byte
// FF AA reg lo hi writes with no ACK: KEY (0x69) = 0xB588 unlocks writes for 10 s, writes
// outside that window are ignored; SAVE (0x00) = 0 stores the registers (--flash), 0xFF
// restarts, 1 restores factory defaults; READADDR (0x27) answers with a 0x5F packet of 4
// registers. The accel offset registers act as output = measured − offset·unit, with a
// per-model unit the protocol never states (here one LSB = --witmotion-offset-lsb-counts
// counts; written to the truth file so tests can check the driver measured it). Faults of
// the model: a Z register with another unit (--witmotion-z-offset-lsb-counts) and a lost
// offset-register write (--witmotion-lose-offset-write N); --witmotion-offsets sets the
// registers an earlier calibration left.
#pragma once

#include <array>
#include <optional>

#include "families/family_sim.hpp"

namespace calib::mock::families {

struct WitMotionModel {
  std::array<double, 3> offset_lsb_counts{2.048, 2.048, 2.048};  // counts per offset LSB, per axis
  std::optional<std::array<std::int16_t, 3>> initial_offsets;    // none: near the truth's bias
  std::uint64_t lose_offset_write = 0;                           // the N-th offset write is lost (0: never)
};

class WitMotionSim final : public FamilySim {
 public:
  WitMotionSim(const FamilyConfig& config, const WitMotionModel& model, std::unique_ptr<PtyEndpoint> pty,
               const Rig& rig, std::int64_t now_ns);
  std::string serial() const override { return serial_; }
  nlohmann::json truth_json() const override;

 protected:
  void handle_bytes(std::span<const std::uint8_t> bytes, std::int64_t now_ns) override;
  void tick(std::int64_t now_ns) override;
  std::int64_t deadline_ns() const override;
  void on_reset(std::int64_t now_ns) override;
  nlohmann::json family_stats() const override;

 private:
  void command(std::uint8_t reg, std::uint16_t value, std::int64_t now_ns);
  void packet(std::uint8_t type, std::array<std::int16_t, 4> words, bool reply);
  void emit(std::int64_t t_ns);
  void load_registers();
  nlohmann::json persisted() const;

  std::string serial_;
  WitMotionModel model_;
  ImuChannel imu_;
  std::array<std::uint16_t, 256> factory_{};
  std::array<std::uint16_t, 256> regs_{};
  std::vector<std::uint8_t> cmd_;
  std::int64_t unlocked_until_ns_ = 0;
  std::int64_t period_ns_ = 100'000'000;
  std::uint64_t index_ = 0;  // packets groups since power-on
  std::uint64_t writes_ignored_ = 0;
  std::uint64_t offset_writes_ = 0;
  std::uint64_t writes_lost_ = 0;
  std::uint64_t reads_ = 0;
  std::uint64_t groups_sent_ = 0;
};

}  // namespace calib::mock::families
