// SPDX-License-Identifier: MIT
// The flash commit state machine (see commit_flow.hpp).
#include "calib/flash/commit_flow.hpp"

#include <cmath>
#include <cstdio>
#include <vector>

#include "record_text.hpp"

namespace calib::flash {
using detail::active_of;
using detail::error_text;
using detail::generation_text;

namespace {

CommitStep step_from_message(const std::string& message) {
  constexpr std::pair<std::string_view, CommitStep> kSteps[] = {
      {"read:", CommitStep::kRead},     {"stage:", CommitStep::kStage},     {"readback:", CommitStep::kReadback},
      {"commit:", CommitStep::kCommit}, {"confirm:", CommitStep::kConfirm},
  };
  for (const auto& [prefix, step] : kSteps) {
    if (message.starts_with(prefix)) return step;
  }
  return CommitStep::kStage;
}

// The message without its leading "<step>: ", so failure_text() does not repeat it.
std::string strip_step(const std::string& message) {
  const auto colon = message.find(": ");
  if (colon == std::string::npos || colon > 9) return message;
  return message.substr(colon + 2);
}

// Every started, unfinished flow (event-loop thread only) and whether the daemon stops.
std::vector<std::weak_ptr<CommitFlow>>& live_flows() {
  static std::vector<std::weak_ptr<CommitFlow>> flows;
  return flows;
}
bool& shutting_down() {
  static bool stopping = false;
  return stopping;
}

CommitFailure stopping_failure() {
  return CommitFailure{CommitStep::kVerify, Error{ErrorCode::kState, "calibd is stopping before the verification pose"},
                       std::nullopt};
}

}  // namespace

void CommitFlow::begin_shutdown(const std::string& reason) {
  shutting_down() = true;
  auto flows = live_flows();  // cancel() may finish a flow, which edits the list
  for (auto& weak : flows) {
    if (auto flow = weak.lock()) flow->cancel(reason);
  }
}

bool CommitFlow::stopping() noexcept {
  return shutting_down();
}

int CommitFlow::running() noexcept {
  auto& flows = live_flows();
  std::erase_if(flows, [](const std::weak_ptr<CommitFlow>& w) { return w.expired(); });
  return static_cast<int>(flows.size());
}

std::string_view step_name(CommitStep step) noexcept {
  switch (step) {
    case CommitStep::kRead:
      return "read";
    case CommitStep::kStage:
      return "stage";
    case CommitStep::kReadback:
      return "readback";
    case CommitStep::kCommit:
      return "commit";
    case CommitStep::kConfirm:
      return "confirm";
    case CommitStep::kOutput:
      return "output";
    case CommitStep::kVerify:
      return "verify";
  }
  return "stage";
}

std::string failure_text(const CommitFailure& f) {
  if (f.step == CommitStep::kVerify && f.check) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "verify: |‖a‖ − g| = %.5f m/s² exceeds the tolerance %.5f m/s²",
                  std::abs(f.check->error_mps2), f.check->tolerance_mps2);
    return buf;
  }
  return std::string(step_name(f.step)) + ": " + error_text(f.error);
}

std::string CommitOutcome::error_text() const {
  if (!failure) return note;
  std::string s = failure_text(*failure);
  if (restore_pending) {
    s += "; " + note;
  } else if (restored) {
    s += "; the previous calibration is active again (" + generation_text(active_generation) + ")";
  } else if (written_generation && active_generation == written_generation) {
    s += "; the new calibration could not be removed: the device applies " + generation_text(active_generation);
  } else {
    s += "; the device keeps " + generation_text(active_generation);
  }
  if (!note.empty()) s += "; " + note;
  return s;
}

std::string CommitOutcome::reason_text() const {
  if (!failure) return note;
  std::string s = failure->step == CommitStep::kVerify && failure->check
                      ? failure_text(*failure).substr(std::string("verify: ").size())
                      : detail::error_text(failure->error);
  if (restored) s += "; the new record was removed again";
  if (!note.empty()) s += "; " + note;
  return s;
}

// What the worker learnt in the writing phase.
struct CommitFlow::Written {
  std::optional<Error> read_error;
  drivers::CalibrationState before;
  std::uint32_t generation = 0;
  Result<drivers::CalibrationState> write = fail(ErrorCode::kInternal, "not written");
  std::optional<Result<drivers::CalibrationState>> after;  // re-read after a failed write
};

CommitFlow::CommitFlow(std::shared_ptr<CommitTarget> target, runtime::Executor& executor, CommitRequest request,
                       CommitCallbacks callbacks)
    : target_(std::move(target)), executor_(executor), request_(std::move(request)), callbacks_(std::move(callbacks)) {}

void CommitFlow::enter(CommitPhase p) {
  phase_ = p;
  if (p != CommitPhase::kDone && callbacks_.phase) callbacks_.phase(p, outcome_);
}

void CommitFlow::start() {
  if (shutting_down()) {
    outcome_.failure = CommitFailure{
        CommitStep::kRead, Error{ErrorCode::kState, "calibd is stopping; the device was not touched"}, std::nullopt};
    enter(CommitPhase::kDone);
    if (callbacks_.done) callbacks_.done(outcome_);
    return;
  }
  live_flows().push_back(weak_from_this());
  enter(CommitPhase::kWriting);
  auto self = shared_from_this();
  auto target = target_;
  const auto value = request_.value;
  const bool archive = static_cast<bool>(callbacks_.archive);
  executor_.submit([self, target, value, archive]() -> runtime::Continuation {
    Written w;
    auto before = target->read();
    if (!before) {
      w.read_error = before.error();
    } else {
      w.before = *before;
      w.generation = before->has_calibration ? before->generation + 1 : 1;
      if (!archive) write_step(*target, value, w);
    }
    return [self, w = std::move(w), archive]() mutable {
      if (archive && !w.read_error) {
        self->on_read(std::move(w));
      } else {
        self->on_written(std::move(w));
      }
    };
  });
}

void CommitFlow::write_step(CommitTarget& target, const drivers::Calibration& value, Written& w) {
  w.write = target.write(value, w.generation);
  if (!w.write) w.after = target.read();
}

void CommitFlow::on_read(Written w) {
  if (auto archived = callbacks_.archive(w.before); !archived) {
    w.read_error = Error{archived.error().code, "archive of the active calibration: " + archived.error().message};
    on_written(std::move(w));  // nothing written
    return;
  }
  auto self = shared_from_this();
  auto target = target_;
  const auto value = request_.value;
  executor_.submit([self, target, value, w = std::move(w)]() mutable -> runtime::Continuation {
    write_step(*target, value, w);
    return [self, w = std::move(w)]() mutable { self->on_written(std::move(w)); };
  });
}

void CommitFlow::on_written(Written w) {
  if (w.read_error) {
    outcome_.failure = CommitFailure{CommitStep::kRead, *w.read_error, std::nullopt};
    callbacks_.audit({std::nullopt, std::nullopt, failure_text(*outcome_.failure)});
    finish({});
    return;
  }
  outcome_.previous_generation = active_of(w.before);
  if (w.before.has_calibration) previous_value_ = w.before.value;
  outcome_.active_generation = outcome_.previous_generation;
  if (!w.write) {
    const Error& e = w.write.error();
    outcome_.failure = CommitFailure{step_from_message(e.message), Error{e.code, strip_step(e.message)}, std::nullopt};
    // Where did the device end up? If the re-read failed too: before the commit the device
    // keeps its record by contract; after it (confirm) assume the new record and revert it,
    // which the device refuses if it is not active.
    std::optional<std::uint32_t> active = outcome_.previous_generation;
    if (w.after && *w.after) {
      active = active_of(**w.after);
    } else if (outcome_.failure->step == CommitStep::kConfirm) {
      active = w.generation;
    }
    const bool changed = active != outcome_.previous_generation;
    if (changed) outcome_.written_generation = w.generation;
    callbacks_.audit({outcome_.previous_generation, changed ? active : std::nullopt, failure_text(*outcome_.failure)});
    if (changed && active) {
      restore(*outcome_.failure, *active);
      return;
    }
    finish({});
    return;
  }
  const auto confirmed = active_of(*w.write);
  if (confirmed != w.generation) {
    outcome_.failure =
        CommitFailure{CommitStep::kConfirm,
                      Error{ErrorCode::kVerifyFailed, "device reports " + generation_text(confirmed) +
                                                          " after writing generation " + std::to_string(w.generation)},
                      std::nullopt};
    outcome_.written_generation = w.generation;
    callbacks_.audit({outcome_.previous_generation, confirmed, failure_text(*outcome_.failure)});
    if (confirmed && confirmed != outcome_.previous_generation) {
      restore(*outcome_.failure, *confirmed);
    } else {
      outcome_.active_generation = confirmed;
      finish({});
    }
    return;
  }
  outcome_.written_generation = w.generation;
  outcome_.active_generation = w.generation;
  callbacks_.audit({outcome_.previous_generation, w.generation, ""});
  if (request_.host_part) {
    const auto& hp = *request_.host_part;
    // A device part that is not affine (a record with quadratic but no temperature terms)
    // cannot be inverted: the write stands as before, only the remainder is not kept.
    if (auto host = make_host_calibration(hp.fit, w.write->value, hp.host_side, hp.session, hp.unix_s)) {
      host_ = std::move(*host);
      host_->board_fit = hp.board_fit;
    } else {
      outcome_.host_calibration_error = host.error().message;
    }
  }
  const bool verify_on_host = host_.has_value() && !target_->can_apply();
  if (!request_.verify.enabled || (!target_->can_apply() && !verify_on_host)) {
    outcome_.host_calibration = host_;
    finish({});
    return;
  }
  if (shutting_down()) {
    restore(stopping_failure(), w.generation);  // an unverified record does not stay
    return;
  }
  if (verify_on_host) {
    on_output({});  // the device's own output, corrected here: nothing to switch
    return;
  }
  auto self = shared_from_this();
  auto target = target_;
  executor_.submit([self, target]() -> runtime::Continuation {
    auto r = target->set_output(drivers::OutputMode::kCalibrated);
    return [self, r]() { self->on_output(r); };
  });
}

void CommitFlow::on_output(Result<void> r) {
  if (r && shutting_down()) {
    restore(stopping_failure(), *outcome_.written_generation);
    return;
  }
  if (!r) {
    restore(CommitFailure{CommitStep::kOutput, Error{r.error().code, "set calibrated output: " + r.error().message},
                          std::nullopt},
            *outcome_.written_generation);
    return;
  }
  const auto& v = request_.verify;
  window_ =
      std::make_unique<VerificationWindow>(v.rate_hz, v.verify_s, v.block_s, v.still_factor, v.still_ceiling_mps2);
  deadline_s_ = callbacks_.mono_s() + v.timeout_s;
  enter(CommitPhase::kVerifying);
}

void CommitFlow::feed(std::span<const drivers::Sample> samples) {
  for (const auto& s : samples) {
    if (phase_ != CommitPhase::kVerifying) return;
    const drivers::Sample sample = host_ && !target_->can_apply() ? host_calibrated_sample(*host_, s) : s;
    if (auto check = window_->push(sample, request_.result)) {
      outcome_.check = *check;
      if (check->passed) {
        end_verification(std::nullopt);
      } else {
        end_verification(
            CommitFailure{CommitStep::kVerify, Error{ErrorCode::kVerifyFailed, "verification failed"}, *check});
      }
    }
  }
}

void CommitFlow::tick() {
  if (phase_ == CommitPhase::kAwaitingDevice && callbacks_.mono_s() > deadline_s_) {
    char buf[96];
    std::snprintf(buf, sizeof buf, "the device did not return within %.0f s", request_.return_wait_s);
    give_up_waiting(buf);
    return;
  }
  if (phase_ == CommitPhase::kVerifying && callbacks_.mono_s() > deadline_s_) {
    end_verification(CommitFailure{
        CommitStep::kVerify, Error{ErrorCode::kTimeout, "no still calibrated output within the verification timeout"},
        std::nullopt});
  }
}

void CommitFlow::target_gone() {
  if (phase_ != CommitPhase::kVerifying) return;  // a running device request fails on its own
  window_.reset();
  outcome_.failure = CommitFailure{
      CommitStep::kVerify, Error{ErrorCode::kDeviceGone, "device lost during the verification pose"}, std::nullopt};
  await_device(*outcome_.written_generation, "verify: device lost during the verification pose");
}

void CommitFlow::cancel(const std::string& reason) {
  if (phase_ == CommitPhase::kAwaitingDevice) {
    give_up_waiting(reason);
    return;
  }
  if (phase_ != CommitPhase::kVerifying) return;
  end_verification(CommitFailure{CommitStep::kVerify, Error{ErrorCode::kState, reason}, std::nullopt});
}

void CommitFlow::await_device(std::uint32_t unverified_generation, const std::string& text) {
  lost_ = LostRecord{unverified_generation, outcome_.previous_generation, previous_value_};
  outcome_.active_generation = unverified_generation;
  deadline_s_ = callbacks_.mono_s() + request_.return_wait_s;
  // Stored before it is announced: the record to restore survives a daemon restart.
  if (callbacks_.lost) callbacks_.lost(*lost_);
  callbacks_.audit({unverified_generation, unverified_generation, text + ": " + pending_text(*lost_)});
  enter(CommitPhase::kAwaitingDevice);
}

void CommitFlow::give_up_waiting(const std::string& why) {
  outcome_.restore_pending = true;
  outcome_.note = pending_text(*lost_) + ": " + why + "; the daemon restores it when the device is attached again";
  finish({});
}

void CommitFlow::restore_done(const RestoreReport& report) {
  if (phase_ != CommitPhase::kAwaitingDevice || report.pending) return;  // still waiting
  outcome_.active_generation = report.active_generation;
  outcome_.restored = report.restored;
  if (!report.restored) outcome_.note = report.text;
  finish(report.raw);
}

void CommitFlow::end_verification(std::optional<CommitFailure> failure) {
  window_.reset();
  if (failure) {
    restore(std::move(*failure), *outcome_.written_generation);
    return;
  }
  outcome_.verified = true;
  outcome_.host_calibration = host_;
  phase_ = CommitPhase::kRestoring;  // no callback: only the output goes back to raw
  auto self = shared_from_this();
  auto target = target_;
  executor_.submit([self, target]() -> runtime::Continuation {
    auto raw = target->set_output(drivers::OutputMode::kRaw);
    return [self, raw]() { self->finish(raw); };
  });
}

void CommitFlow::restore(CommitFailure failure, std::uint32_t active_generation) {
  outcome_.failure = std::move(failure);
  enter(CommitPhase::kRestoring);
  auto self = shared_from_this();
  auto target = target_;
  const auto previous = previous_value_;
  const auto previous_generation = outcome_.previous_generation;
  executor_.submit([self, target, previous, previous_generation, active_generation]() -> runtime::Continuation {
    auto raw = target->set_output(drivers::OutputMode::kRaw);
    auto st = target->revert(active_generation);
    std::string how = "revert";
    if (!st && st.error().code == ErrorCode::kUnsupported && previous) {
      st = target->write(*previous, active_generation + 1);  // same parameters, a new generation
      how = "rewrite of the previous parameters";
    }
    return [self, raw, st, how, previous_generation, active_generation]() {
      auto& o = self->outcome_;
      const std::string after = "restore after " + std::string(step_name(o.failure->step)) + " failure";
      if (!st && st.error().code == ErrorCode::kDeviceGone) {
        self->await_device(active_generation, after + ": device gone");  // the record stays until it returns
        return;
      }
      if (!st) {
        o.active_generation = active_generation;
        o.note = "restoring the previous calibration failed: " + error_text(st.error());
        self->callbacks_.audit({active_generation, active_generation, after + " failed: " + error_text(st.error())});
      } else {
        o.active_generation = active_of(*st);
        // A rewrite carries the old parameters under a new generation; a revert must show
        // exactly the previous generation (or the empty state).
        o.restored = how == "revert" ? o.active_generation == previous_generation : st->has_calibration;
        if (!o.restored) o.note = "the device reports " + generation_text(o.active_generation) + " after the " + how;
        self->callbacks_.audit({active_generation, o.active_generation,
                                after + " (" + how + "): " + generation_text(o.active_generation) + " active"});
      }
      self->finish(raw);
    };
  });
}

void CommitFlow::finish(const Result<void>& raw) {
  if (!raw) {
    const std::string text = "could not switch back to raw output: " + error_text(raw.error());
    outcome_.note = outcome_.note.empty() ? text : outcome_.note + "; " + text;
  }
  enter(CommitPhase::kDone);
  std::erase_if(live_flows(), [this](const std::weak_ptr<CommitFlow>& w) {
    auto flow = w.lock();
    return !flow || flow.get() == this;
  });
  if (callbacks_.done) callbacks_.done(outcome_);
}

}  // namespace calib::flash
