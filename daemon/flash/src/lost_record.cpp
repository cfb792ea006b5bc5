// SPDX-License-Identifier: MIT
// The restore of a record left unverified by a lost device (see lost_record.hpp).
#include "calib/flash/lost_record.hpp"

#include "record_text.hpp"

namespace calib::flash {
using detail::active_of;
using detail::error_text;
using detail::generation_text;

namespace {

bool same_parameters(const drivers::Calibration& a, const drivers::Calibration& b) {
  return a.matrix == b.matrix && a.bias == b.bias && a.quadratic == b.quadratic && a.bias_tc == b.bias_tc &&
         a.scale_tc == b.scale_tc;
}

}  // namespace

std::string pending_text(const LostRecord& lost) {
  return "unverified generation " + std::to_string(lost.unverified_generation) + " active, restore pending (to " +
         generation_text(lost.previous_generation) + ")";
}

RestoreReport restore_lost_record(CommitTarget& target, const LostRecord& lost) {
  RestoreReport r;
  r.raw = target.can_apply() ? target.set_output(drivers::OutputMode::kRaw) : Result<void>{};
  auto now = target.read();
  if (!now) {
    r.text = "restore at re-attach: reading the active record failed (" + error_text(now.error()) + "); " +
             pending_text(lost);
    return r;
  }
  r.pending = false;
  r.active_generation = active_of(*now);
  // A device without generations (a MAVLink board: parameters, no record) reads back as the
  // previous generation whatever it applies: its parameters tell.
  const bool same_generation_other_values = r.active_generation == lost.previous_generation && lost.previous_value &&
                                            now->has_calibration && !same_parameters(now->value, *lost.previous_value);
  if (r.active_generation == lost.previous_generation && !same_generation_other_values) {
    r.restored = true;
    r.text = "restore at re-attach: " + generation_text(r.active_generation) +
             " already active (the unverified record did not stay)";
    return r;
  }
  if (r.active_generation != lost.unverified_generation && !same_generation_other_values) {
    r.text = "restore at re-attach: the device applies " + generation_text(r.active_generation) +
             ", neither the unverified generation " + std::to_string(lost.unverified_generation) + " nor " +
             generation_text(lost.previous_generation) + "; left unchanged";
    return r;
  }
  auto st = target.revert(lost.unverified_generation);
  std::string how = "revert";
  if (!st && st.error().code == ErrorCode::kUnsupported && lost.previous_value) {
    st = target.write(*lost.previous_value, lost.unverified_generation + 1);
    how = "rewrite of the previous parameters";
  }
  if (!st) {
    r.pending = st.error().code == ErrorCode::kDeviceGone || st.error().code == ErrorCode::kTimeout;
    r.text = "restore at re-attach (" + how + ") failed: " + error_text(st.error()) + "; " +
             generation_text(r.active_generation) + " active";
    return r;
  }
  r.active_generation = active_of(*st);
  r.restored = how == "revert" ? r.active_generation == lost.previous_generation : st->has_calibration;
  r.text = "restore at re-attach (" + how + "): " + generation_text(r.active_generation) + " active";
  return r;
}

}  // namespace calib::flash
