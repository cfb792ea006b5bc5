// SPDX-License-Identifier: MIT
// Device side of the wire protocol (proto/wire): the request handler a firmware runs.
//
// Problem: every host request must get exactly one reply (the listed reply or a NAK with
// a reason), whatever the host sends: unknown types, wrong payload lengths, values out of
// range, stage/commit in the wrong order, stale generations. Calibration writes go through
// the firmware store (cal_store.c) so a power cut in the middle of a commit leaves exactly
// the old or the new record active. Replies reuse the request's sequence number;
// device-originated frames (samples) carry the device's own 16-bit counter.
// The handler owns no I/O: it appends encoded frames to a byte vector.
#pragma once

#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "cal_store.h"
#include "calib/proto/wire.hpp"
#include "nor_flash.hpp"

namespace calib::mock {

inline constexpr std::uint32_t kSlot0Addr = 0;
inline constexpr std::uint32_t kSlot1Addr = NorFlash::kSectorSize;
inline constexpr std::size_t kFlashBytes = std::size_t{2} * NorFlash::kSectorSize;

struct FirmwareConfig {
  proto::DeviceInfo info;   // rate_hz = the power-on rate
  bool nak_writes = false;  // refuse CAL_STAGE / CAL_COMMIT / CAL_REVERT with kWriteRefused
  // One calibration step that misbehaves (--fail-cal-step), for the host's failure paths:
  // kReadback: CAL_READ_STAGED reports a record that differs from the staged one;
  // kCommit: CAL_COMMIT answers NAK flash_error without touching flash;
  // kConfirm: CAL_COMMIT writes the record, CAL_CONFIRM answers NAK flash_error;
  // kOutput: SET_OUTPUT_MODE calibrated answers NAK flash_error;
  // kApply: calibrated output is a tenth of what the active record gives (a firmware that
  // applies its record wrongly, so the host's verification pose fails).
  enum class FailStep { kNone, kReadback, kCommit, kConfirm, kOutput, kApply };
  FailStep fail_step = FailStep::kNone;
  // A silent device (--silent-cal-read): CAL_READ gets no reply at all, so every host read
  // of the calibration runs into its timeouts (the one exception to "exactly one reply").
  bool silent_cal_read = false;
  std::uint32_t declared_rate_hz = 0;  // nonzero: the rate INFO reports instead of the real one
};

// What the handler asks of the device around it after a request.
struct FirmwareEvents {
  bool rate_changed = false;
  bool stream_started = false;
  bool rebooted = false;
  bool committed = false;
};

class Firmware {
 public:
  Firmware(FirmwareConfig config, NorFlash& flash);

  // Handles one decoded request, appending the encoded reply to `out`.
  FirmwareEvents handle(const proto::FrameView& frame, std::vector<std::uint8_t>& out);

  bool streaming() const noexcept { return streaming_; }
  std::uint32_t rate_hz() const noexcept { return info_.rate_hz; }
  proto::OutputMode output_mode() const noexcept { return mode_; }
  const std::optional<cal_record>& active_record() const noexcept { return active_; }
  const proto::DeviceInfo& info() const noexcept { return info_; }
  std::uint16_t next_tx_seq() noexcept { return tx_seq_++; }

  std::uint64_t flash_ops_last_update() const noexcept { return flash_ops_last_update_; }
  std::uint64_t commits() const noexcept { return commits_; }
  std::uint64_t naks_sent() const noexcept { return naks_sent_; }
  std::uint64_t writes_refused() const noexcept { return writes_refused_; }

 private:
  void boot();  // power-on state: raw output, not streaming, flash reloaded
  void reply(proto::MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload,
             std::vector<std::uint8_t>& out);
  void ack(const proto::FrameView& f, std::vector<std::uint8_t>& out);
  void nak(const proto::FrameView& f, proto::NakCode code, std::vector<std::uint8_t>& out);
  void cal_info(const proto::FrameView& f, std::vector<std::uint8_t>& out);
  FirmwareEvents handle_cal(const proto::FrameView& f, std::vector<std::uint8_t>& out);

  FirmwareConfig config_;
  NorFlash& flash_;
  cal_store store_{};
  bool store_ok_ = false;
  proto::DeviceInfo info_;
  bool streaming_ = false;
  proto::OutputMode mode_ = proto::OutputMode::kRaw;
  std::optional<cal_record> active_;
  std::uint8_t active_slot_ = CAL_STORE_NO_SLOT;
  std::optional<cal_record> staged_;
  std::uint16_t tx_seq_ = 0;
  std::uint64_t flash_ops_last_update_ = 0;
  std::uint64_t commits_ = 0;
  std::uint64_t naks_sent_ = 0;
  std::uint64_t writes_refused_ = 0;
};

}  // namespace calib::mock
