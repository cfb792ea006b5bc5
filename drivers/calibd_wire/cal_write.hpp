// SPDX-License-Identifier: MIT
// The host side of the calibration write sequence (proto/wire/calibration-record.md §4):
// validate → CAL_READ → CAL_STAGE → CAL_READ_STAGED and compare → CAL_COMMIT and compare →
// CAL_CONFIRM (device reloads flash as at boot) and compare. Problem: every step can fail
// (NAK, timeout, a device that stores something else than it was sent, a lost commit reply);
// the device must keep its old record on every failure and the caller must learn which step
// failed: every error message starts with the step ("record: ", "read: ", "stage: ",
// "readback: ", "commit: ", "confirm: "). Survives: a lost commit reply (the retry's NAK is
// resolved by CAL_READ, so a commit is never reported failed when it happened, and never repeated),
// mismatches at any read-back (kVerifyFailed naming the field), NAKs (kNak naming the step).
#pragma once

#include <cstdint>

#include "calib/proto/wire.hpp"
#include "calib/result.hpp"

namespace calib::drivers::wire {

// The requests the sequence needs; the calibd-wire device implements them over its mailbox.
class CalRequests {
 public:
  virtual ~CalRequests() = default;
  virtual Result<proto::CalInfo> cal_read() = 0;
  virtual Result<void> cal_stage(const cal_record& record) = 0;
  virtual Result<proto::CalInfo> cal_read_staged() = 0;
  // `attempts_used` > 1 when the request was retransmitted.
  virtual Result<proto::CalInfo> cal_commit(std::uint32_t generation, int& attempts_used) = 0;
  virtual Result<proto::CalInfo> cal_confirm(std::uint32_t generation) = 0;
};

// Generation 0 in `record` means "active + 1"; otherwise it must exceed the active one.
Result<proto::CalInfo> write_calibration_sequence(CalRequests& device, const cal_record& record);

}  // namespace calib::drivers::wire
