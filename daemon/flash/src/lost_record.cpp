// SPDX-License-Identifier: MIT
// The restore of a record left unverified by a lost device (see lost_record.hpp).
#include "calib/flash/lost_record.hpp"

namespace calib::flash {
namespace {

std::string lost_generation_text(std::optional<std::uint32_t> g) {
  return g ? "generation " + std::to_string(*g) : std::string("the empty state (no calibration)");
}

std::optional<std::uint32_t> lost_active_of(const drivers::CalibrationState& st) {
  return st.has_calibration ? std::optional<std::uint32_t>(st.generation) : std::nullopt;
}

std::string lost_error_text(const Error& e) {
  return std::string(error_code_name(e.code)) + ": " + e.message;
}

}  // namespace

std::string pending_text(const LostRecord& lost) {
  return "unverified generation " + std::to_string(lost.unverified_generation) + " active, restore pending (to " +
         lost_generation_text(lost.previous_generation) + ")";
}

RestoreReport restore_lost_record(CommitTarget& target, const LostRecord& lost) {
  RestoreReport r;
  r.raw = target.can_apply() ? target.set_output(drivers::OutputMode::kRaw) : Result<void>{};
  auto now = target.read();
  if (!now) {
    r.text = "restore at re-attach: reading the active record failed (" + lost_error_text(now.error()) + "); " +
             pending_text(lost);
    return r;
  }
  r.pending = false;
  r.active_generation = lost_active_of(*now);
  if (r.active_generation == lost.previous_generation) {
    r.restored = true;
    r.text = "restore at re-attach: " + lost_generation_text(r.active_generation) +
             " already active (the unverified record did not stay)";
    return r;
  }
  if (r.active_generation != lost.unverified_generation) {
    r.text = "restore at re-attach: the device applies " + lost_generation_text(r.active_generation) +
             ", neither the unverified generation " + std::to_string(lost.unverified_generation) + " nor " +
             lost_generation_text(lost.previous_generation) + "; left unchanged";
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
    r.text = "restore at re-attach (" + how + ") failed: " + lost_error_text(st.error()) + "; " +
             lost_generation_text(r.active_generation) + " active";
    return r;
  }
  r.active_generation = lost_active_of(*st);
  r.restored = how == "revert" ? r.active_generation == lost.previous_generation : st->has_calibration;
  r.text = "restore at re-attach (" + how + "): " + lost_generation_text(r.active_generation) + " active";
  return r;
}

}  // namespace calib::flash
