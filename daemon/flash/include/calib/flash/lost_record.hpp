// SPDX-License-Identifier: MIT
// A device lost while an unverified record was active, and the restore when it returns.
//
// Problem: a device can vanish (unplugged, powered off, its port gone) after a new record
// was committed and before its verification passed, or while the restore of a failed
// verification ran. The record it applies is then not proven, and nothing can be done
// until it is back — which may be after the flow gave up waiting, or after a daemon
// restart. A LostRecord says exactly what is believed active (the unverified generation)
// and what must come back (the previous generation, or the empty state); the service keeps
// it in the store until restore_lost_record() ran on the returned device.
//
// restore_lost_record() (blocking, on the device's lane) first reads what the device
// applies, so it never removes a record it did not write:
//   - the unverified generation is active → raw output, revert it (a target that cannot
//     revert gets the previous parameters written back as a new generation, when known);
//   - the previous generation (or the empty state) is already active → nothing to undo,
//     unless the previous parameters are known and differ from what it applies: a device
//     without generations (MAVLink parameters read back as generation 0) then gets them
//     written back;
//   - anything else → left unchanged and reported (someone else wrote the device).
// A device that is gone again or does not answer the read keeps the restore pending.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "calib/drivers/calibration.hpp"
#include "calib/flash/commit_target.hpp"

namespace calib::flash {

struct LostRecord {
  std::uint32_t unverified_generation = 0;           // believed active
  std::optional<std::uint32_t> previous_generation;  // to restore (none: the empty state)
  // The previous parameters, for a target that cannot revert; known only in the daemon run
  // that wrote the record.
  std::optional<drivers::Calibration> previous_value;
};

struct RestoreReport {
  bool pending = true;    // nothing was decided (device gone again, read failed): try at the next attach
  bool restored = false;  // the previous record (or the empty state) is active now
  std::optional<std::uint32_t> active_generation;  // what the device applies afterwards (none: empty)
  std::string text;                                // audit/operator text: what was found and done
  Result<void> raw;                                // switching back to raw output
};

// "unverified generation N active, restore pending (the previous record: generation P)"
std::string pending_text(const LostRecord& lost);

RestoreReport restore_lost_record(CommitTarget& target, const LostRecord& lost);

}  // namespace calib::flash
