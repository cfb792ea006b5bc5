// SPDX-License-Identifier: MIT
// The narrow view of a device that the flash commit flow needs: read, write and revert its
// calibration, switch its output. Implemented over drivers::Device by the one adapter in
// device_commit_target.hpp; tests implement it directly.
//
// Threading: every call blocks (device round trips, flash programming) and runs on the
// worker executor, never on the event-loop thread; one call at a time per target.
#pragma once

#include <cstdint>

#include "calib/drivers/calibration.hpp"
#include "calib/result.hpp"

namespace calib::flash {

class CommitTarget {
 public:
  virtual ~CommitTarget() = default;

  virtual bool can_store() const = 0;  // the device holds a calibration (flash)
  virtual bool can_apply() const = 0;  // the device can output calibrated samples

  virtual Result<drivers::CalibrationState> read() = 0;
  // Writes `value` as `generation` (stage → read back and compare → commit → confirm →
  // compare). The error message starts with the failing step: "stage: ", "readback: ",
  // "commit: " or "confirm: ". On a stage/readback/commit failure the device keeps its
  // previous record; after a confirm failure the new record may be active.
  virtual Result<drivers::CalibrationState> write(const drivers::Calibration& value, std::uint32_t generation) = 0;
  // Drops the active record `generation`: the record active before it (or the empty state)
  // becomes active again. kUnsupported when the device cannot.
  virtual Result<drivers::CalibrationState> revert(std::uint32_t generation) = 0;
  virtual Result<void> set_output(drivers::OutputMode mode) = 0;
};

}  // namespace calib::flash
