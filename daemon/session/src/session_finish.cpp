// SPDX-License-Identifier: MIT
// The session FSM after the last pose: per device solve on the worker, acceptance, the flash
// commit flow (flash::CommitFlow) when write was asked, the outcome and the end of the
// session (see session.hpp).
#include <algorithm>
#include <cstdio>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/device_commit_target.hpp"
#include "calib/session/session.hpp"

namespace calib::session {
namespace {

std::string error_text(const Error& e) {
  return std::string(error_code_name(e.code)) + ": " + e.message;
}

}  // namespace

std::vector<solver::PoseWindow> Session::collected_windows(const Slot& slot) const {
  std::vector<solver::PoseWindow> windows;
  for (std::size_t p = 0; p < status_.size(); ++p) {
    if (status_[p] != PoseStatus::kDone) continue;
    auto it = slot.windows.find(static_cast<int>(p));
    if (it != slot.windows.end()) windows.push_back(it->second);
  }
  return windows;
}

solver::SolveOptions Session::solve_options(const Slot& slot) const {
  solver::SolveOptions opt = options_.solve;
  opt.nominal_units_per_g = slot.units_per_g;
  if (slot.device) {
    const auto& caps = slot.device->capabilities();
    opt.range_units = caps.range_g * caps.counts_per_g;
  }
  return opt;
}

void Session::begin_solve() {
  set_state(SessionState::kSolving);
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    auto& slot = slots_[i];
    if (slot.phase != Phase::kCollect) continue;
    slot.phase = Phase::kSolving;
    auto solve = deps_.solve;
    std::weak_ptr<Session> weak = weak_from_this();
    deps_.executor->submit(
        [weak, i, solve, windows = collected_windows(slot), opt = solve_options(slot)]() -> runtime::Continuation {
          auto result = solve(windows, opt);
          return [weak, i, result = std::move(result)]() mutable {
            if (auto self = weak.lock()) self->on_solved(i, std::move(result));
          };
        });
  }
}

void Session::on_solved(std::size_t i, Result<solver::CalibrationResult> result) {
  if (is_terminal(state_)) return;
  auto& slot = slots_[i];
  if (!result) {
    slot.outcome.error = "solve: " + error_text(result.error());
    emit_outcome_event(EventType::kSolved, slot);
    finalize(i);
    return;
  }
  slot.outcome.result = std::move(*result);
  slot.phase = Phase::kSolved;
  emit_outcome_event(EventType::kSolved, slot);
  if (!slot.outcome.result->accepted) {
    std::string why;
    for (const auto& r : slot.outcome.result->reasons) why += (why.empty() ? "" : "; ") + r.code + ": " + r.detail;
    slot.outcome.error = "not accepted: " + (why.empty() ? std::string("solver verdict") : why);
    finalize(i);
    return;
  }
  if (slot.device && !slot.device->capabilities().flash_calibration) {
    keep_host_side(slot);  // nothing can go on the device: the whole fit stays host-side
  }
  if (!options_.write) {
    finalize(i);
    return;
  }
  if (slot.device && slot.device->capabilities().flash_calibration) {
    auto value = flash::calibration_from_result(*slot.outcome.result, static_cast<std::uint64_t>(deps_.now_s()));
    if (value) {
      if (auto model = flash::board_fit_model(slot.device->plan_storage(*value), *slot.outcome.result)) {
        begin_board_fit(i, *model);
        return;
      }
    }
  }
  begin_write(i);
}

void Session::begin_board_fit(std::size_t i, solver::Model model) {
  auto& slot = slots_[i];
  auto solve = deps_.solve;
  std::weak_ptr<Session> weak = weak_from_this();
  deps_.executor->submit([weak, i, solve, windows = collected_windows(slot),
                          opt = flash::board_fit_options(solve_options(slot), model)]() -> runtime::Continuation {
    auto result = solve(windows, opt);
    return [weak, i, result = std::move(result)]() mutable {
      auto self = weak.lock();
      if (!self || is_terminal(self->state_)) return;
      auto& s = self->slots_[i];
      if (result) {
        s.board_result = std::move(*result);
      } else {
        // The write goes on with the plan's part of the session fit (its diagonal and offsets).
        SessionEvent ev = self->new_event(EventType::kLog);
        ev.device = s.spec.id;
        ev.message = "device " + s.spec.serial + ": the board's own fit failed (" + error_text(result.error()) +
                     "); the board gets the session fit's part it can hold";
        self->emit(std::move(ev));
      }
      self->begin_write(i);
    };
  });
}

void Session::begin_write(std::size_t i) {
  if (stopped_ || is_terminal(state_)) return;  // e.g. the solved event could not be stored
  auto& slot = slots_[i];
  if (!slot.device) {
    slot.outcome.error = "write: device unplugged before the write; nothing written";
    finalize(i);
    return;
  }
  if (flash::CommitFlow::stopping()) {
    slot.outcome.error = "write: calibd is stopping; nothing written";
    finalize(i);
    return;
  }
  // Nothing is written for a result the store does not hold, nor without the record that a
  // write begins (so a write that happens is in the audit trail, or the daemon halts).
  if (!stored(deps_.observer->on_outcome(id_, slot.outcome), "result")) return;
  if (!stored(deps_.observer->on_flash_begin(id_, slot.spec.serial, options_.uid), "flash write record")) return;
  auto value = flash::calibration_from_result(*slot.outcome.result, static_cast<std::uint64_t>(deps_.now_s()));
  if (!value) {
    slot.outcome.error = "write failed at stage: " + error_text(value.error()) + "; nothing written";
    finalize(i);
    return;
  }
  slot.phase = Phase::kWriting;
  if (state_ == SessionState::kSolving) set_state(SessionState::kWriting);
  flash::CommitRequest request;
  const drivers::StoragePlan plan = slot.device->plan_storage(*value);
  if (!plan.complete) {
    request.host_part = flash::HostPartRequest{*value, plan.host_side, id_, value->calibrated_unix_s, std::nullopt};
    request.value = plan.on_device;
    if (slot.board_result) {
      auto board = flash::calibration_from_result(*slot.board_result, value->calibrated_unix_s);
      if (board) {
        request.value = slot.device->plan_storage(*board).on_device;
        request.host_part->board_fit = flash::board_fit_report(*slot.board_result, *slot.outcome.result);
        slot.outcome.board_fit = request.host_part->board_fit;
      }
    }
  } else {
    request.value = std::move(*value);
  }
  request.result = *slot.outcome.result;
  request.verify.enabled = options_.verify;
  request.verify.rate_hz = slot.rate_hz;
  request.verify.verify_s = options_.verify_s;
  request.verify.block_s = options_.block_s;
  request.verify.still_factor = options_.thresholds.still_factor;
  request.verify.still_ceiling_mps2 = options_.thresholds.still_threshold_mps2;
  request.verify.timeout_s = options_.verify_timeout_s;
  request.return_wait_s = deps_.device_return_wait_s;
  std::weak_ptr<Session> weak = weak_from_this();
  const std::string serial = slot.spec.serial;
  flash::CommitCallbacks callbacks;
  callbacks.mono_s = deps_.mono_s;
  callbacks.audit = [weak, serial](const flash::AuditEntry& a) {
    if (auto self = weak.lock()) {
      (void)self->stored(self->deps_.observer->on_flash_write(self->id_, serial, self->options_.uid, a.old_generation,
                                                              a.new_generation, a.text),
                         "flash write record");
    }
  };
  callbacks.lost = [weak, serial](const flash::LostRecord& lost) {
    // A failure halts the daemon (the store's halt_reason); the flow waits all the same.
    if (auto self = weak.lock())
      (void)self->deps_.observer->on_restore_pending(self->id_, serial, self->options_.uid, lost);
  };
  callbacks.archive = [weak, serial](const drivers::CalibrationState& active) -> Result<void> {
    auto self = weak.lock();
    if (!self) return fail(ErrorCode::kState, "the session is gone");
    return self->deps_.observer->on_archive(self->id_, serial, active);
  };
  callbacks.phase = [weak, i](flash::CommitPhase p, const flash::CommitOutcome& o) {
    if (auto self = weak.lock()) self->on_commit_phase(i, p, o);
  };
  callbacks.done = [weak, i](const flash::CommitOutcome& o) {
    if (auto self = weak.lock()) self->on_commit_done(i, o);
  };
  runtime::Executor& lane = deps_.device_executor ? deps_.device_executor(serial) : *deps_.executor;
  slot.commit = std::make_shared<flash::CommitFlow>(std::make_shared<flash::DeviceCommitTarget>(slot.device), lane,
                                                    std::move(request), std::move(callbacks));
  slot.commit->start();
}

void Session::keep_host_side(const Slot& slot) {
  auto value = flash::calibration_from_result(*slot.outcome.result, static_cast<std::uint64_t>(deps_.now_s()));
  if (!value) return;  // not finite: nothing worth keeping
  // Not plan_storage()'s words: a family may describe what its device could hold (x-IMU3)
  // while calibd writes nothing to it.
  auto host = flash::make_host_calibration(*value, std::nullopt, "everything (calibd stores nothing on this device)",
                                           id_, value->calibrated_unix_s);
  if (host) (void)deps_.observer->on_host_calibration(slot.spec.serial, *host);
}

void Session::apply_commit(DeviceOutcome& out, const flash::CommitOutcome& o) {
  out.written = o.written_generation.has_value();
  out.generation = o.active_generation;
  out.previous_generation = o.previous_generation;
  out.verified = o.verified;
  if (o.check) {
    out.verify_error_mps2 = o.check->error_mps2;
    out.verify_tolerance_mps2 = o.check->tolerance_mps2;
  }
}

void Session::on_commit_phase(std::size_t i, flash::CommitPhase phase, const flash::CommitOutcome& o) {
  if (is_terminal(state_)) return;
  auto& slot = slots_[i];
  if (phase == flash::CommitPhase::kRestoring) {
    slot.phase = Phase::kRestoring;
    return;
  }
  if (phase == flash::CommitPhase::kAwaitingDevice) {
    slot.phase = Phase::kAwaitingDevice;
    apply_commit(slot.outcome, o);
    SessionEvent ev = new_event(EventType::kLog);
    ev.device = slot.spec.id;
    char wait[32];
    std::snprintf(wait, sizeof wait, "%.0f s", deps_.device_return_wait_s);
    ev.message = "device " + slot.spec.serial + " lost before its new calibration was verified (" +
                 flash::failure_text(*o.failure) + "): unverified generation " +
                 std::to_string(o.active_generation.value_or(0)) +
                 " is active; the previous calibration is restored as soon as it is back (waiting up to " + wait + ")";
    emit(std::move(ev));
    return;
  }
  if (phase != flash::CommitPhase::kVerifying) return;
  slot.phase = Phase::kVerifying;
  apply_commit(slot.outcome, o);
  emit_outcome_event(EventType::kWritten, slot);
  slot.written_reported = true;
  set_state(SessionState::kVerifying);
  SessionEvent p = new_event(EventType::kLog);
  p.device = slot.spec.id;
  p.message = "verification pose: hold the fixture still";
  emit(std::move(p));
}

void Session::on_commit_done(std::size_t i, const flash::CommitOutcome& o) {
  auto& slot = slots_[i];
  apply_commit(slot.outcome, o);
  if (o.ok() && o.host_calibration) (void)deps_.observer->on_host_calibration(slot.spec.serial, *o.host_calibration);
  if (o.host_calibration_error && !is_terminal(state_)) {
    SessionEvent ev = new_event(EventType::kLog);
    ev.device = slot.spec.id;
    ev.message = "device " + slot.spec.serial + ": " + *o.host_calibration_error;
    emit(std::move(ev));
  }
  if (!o.ok()) {
    const bool at_write =
        o.failure->step != flash::CommitStep::kOutput && o.failure->step != flash::CommitStep::kVerify;
    slot.outcome.error = (at_write ? "write failed at " : "") + o.error_text();
  } else if (!o.note.empty()) {
    slot.outcome.error = o.note;
  }
  if (is_terminal(state_)) {
    // Aborted or stopped meanwhile: the store gets the final state (a failure is logged).
    (void)deps_.observer->on_outcome(id_, slot.outcome);
    return;
  }
  emit_outcome_event(slot.written_reported ? EventType::kVerified : EventType::kWritten, slot);
  finalize(i);
}

void Session::emit_outcome_event(EventType type, const Slot& slot) {
  SessionEvent ev = new_event(type);
  ev.device = slot.spec.id;
  ev.outcome = slot.outcome;
  emit(std::move(ev));
}

void Session::finalize(std::size_t i) {
  auto& slot = slots_[i];
  slot.phase = Phase::kFinal;
  slot.outcome.final = true;
  if (!stored(deps_.observer->on_outcome(id_, slot.outcome), "result")) return;
  if (is_terminal(state_)) return;
  emit_outcome_event(EventType::kDeviceDone, slot);
  maybe_finish();
}

void Session::maybe_finish() {
  if (!std::all_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.phase == Phase::kFinal; })) {
    // Report the most advanced step still running.
    bool verifying = false;
    bool writing = false;
    for (const auto& s : slots_) {
      verifying = verifying || s.phase == Phase::kVerifying || s.phase == Phase::kRestoring ||
                  s.phase == Phase::kAwaitingDevice;
      writing = writing || s.phase == Phase::kWriting;
    }
    if (verifying && state_ != SessionState::kVerifying)
      set_state(SessionState::kVerifying);
    else if (!verifying && writing && state_ != SessionState::kWriting)
      set_state(SessionState::kWriting);
    return;
  }
  const bool any_ok = std::any_of(slots_.begin(), slots_.end(), [](const Slot& s) { return !s.outcome.error; });
  finished_mono_s_ = deps_.mono_s();
  set_state(any_ok ? SessionState::kDone : SessionState::kFailed);
  emit(new_event(EventType::kFinished));
}

}  // namespace calib::session
