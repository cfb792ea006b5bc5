// SPDX-License-Identifier: MIT
// The session FSM's lifecycle: construction and restore, device attach/detach, sample
// routing, operator requests (confirm, skip, redo, abort) and event emission. Collection and
// prompts: session_collect.cpp; solve, flash write and outcomes: session_finish.cpp. The
// states, transitions and failure handling are described in session.hpp.
#include "calib/session/session.hpp"

#include <algorithm>
#include <cmath>

namespace calib::session {

Session::Session(std::string id, SessionOptions options, std::vector<SlotSpec> slots, SessionDeps deps)
    : id_(std::move(id)), options_(std::move(options)), deps_(std::move(deps)) {
  status_.assign(options_.plan.size(), PoseStatus::kPending);
  for (auto& spec : slots) {
    Slot s;
    s.spec = std::move(spec);
    s.outcome.id = s.spec.id;
    s.outcome.serial = s.spec.serial;
    slots_.push_back(std::move(s));
  }
  created_s_ = deps_.now_s();
  started_mono_s_ = deps_.mono_s();
}

void Session::start(std::optional<RestoredState> restored) {
  if (restored) {
    if (restored->status.size() == status_.size()) status_ = restored->status;
    seq_ = restored->last_seq;
    created_s_ = restored->created_s;
    // The time the daemon was down is only known from the wall clock; what runs from here
    // on is measured on the monotonic one.
    started_mono_s_ = deps_.mono_s() - std::max(0.0, deps_.now_s() - created_s_);
    for (auto& slot : slots_) {
      auto it = restored->windows.find(slot.spec.serial);
      if (it == restored->windows.end()) continue;
      for (const auto& [pose, w] : it->second) {
        if (pose >= 0 && static_cast<std::size_t>(pose) < status_.size() &&
            status_[static_cast<std::size_t>(pose)] == PoseStatus::kDone) {
          slot.windows[pose] = w;
        }
      }
    }
    // A pose is only done when every device has its window.
    for (std::size_t p = 0; p < status_.size(); ++p) {
      if (status_[p] != PoseStatus::kDone) continue;
      for (const auto& slot : slots_) {
        if (!slot.windows.contains(static_cast<int>(p))) status_[p] = PoseStatus::kPending;
      }
    }
    SessionEvent ev = new_event(EventType::kLog);
    ev.message = "session restored after a daemon restart with " + std::to_string(poses_done()) + " completed poses";
    emit(std::move(ev));
  }
  prompt_since_s_ = deps_.mono_s();
  resume_state_ = SessionState::kWaitingStill;
  const bool all_attached =
      std::all_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.device != nullptr; });
  if (!all_attached) {
    set_state(SessionState::kPaused);
    return;
  }
  set_state(SessionState::kWaitingStill);
  after_pose_change();
}

Session::Slot* Session::find(const std::string& serial) {
  for (auto& s : slots_) {
    if (s.spec.serial == serial) return &s;
  }
  return nullptr;
}

bool Session::uses(const std::string& serial) const {
  return std::any_of(slots_.begin(), slots_.end(), [&](const Slot& s) { return s.spec.serial == serial; });
}

std::vector<std::string> Session::serials() const {
  std::vector<std::string> out;
  for (const auto& s : slots_) out.push_back(s.spec.serial);
  return out;
}

int Session::poses_done() const {
  return static_cast<int>(std::count(status_.begin(), status_.end(), PoseStatus::kDone));
}

std::vector<DeviceOutcome> Session::outcomes() const {
  std::vector<DeviceOutcome> out;
  for (const auto& s : slots_) out.push_back(s.outcome);
  return out;
}

std::optional<double> Session::wall_s() const {
  if (!is_terminal(state_)) return std::nullopt;
  return finished_mono_s_ - started_mono_s_;
}

void Session::configure_slot(Slot& slot) {
  const auto& caps = slot.device->capabilities();
  slot.units_per_g = caps.counts_per_g > 0 ? caps.counts_per_g : 1.0;
  slot.rate_hz = caps.rate_hz > 0 ? caps.rate_hz : 100.0;
  signal::StillDetectorConfig cfg;
  cfg.block_s = options_.block_s;
  cfg.k_sigma = options_.thresholds.still_factor;
  cfg.ceiling_units = options_.thresholds.still_threshold_mps2 / options_.solve.g_mps2 * slot.units_per_g;
  // Integer counts quantise: a still block can show σ of one count.
  cfg.floor_units = slot.units_per_g >= 1000.0 ? 1.0 : 2e-5 * slot.units_per_g;
  cfg.floor_units = std::min(cfg.floor_units, cfg.ceiling_units);
  if (!slot.detector) slot.detector = std::make_unique<signal::StillDetector>(cfg, slot.rate_hz);
  if (!slot.noise) {
    NoiseWatchConfig nw;
    nw.window_blocks = std::max(5, static_cast<int>(std::lround(2.0 / options_.block_s)));
    nw.k_sigma = options_.thresholds.still_factor;
    nw.max_threshold_units = std::max(
        cfg.ceiling_units, options_.thresholds.still_threshold_max_mps2 / options_.solve.g_mps2 * slot.units_per_g);
    slot.noise = std::make_unique<NoiseWatch>(nw);
  }
  // The still time that qualifies a pose is part of its collection (no added latency).
  const double collect_s = std::max(options_.collect_s, options_.thresholds.still_s);
  slot.collect_samples =
      std::max(slot.detector->block_samples(), static_cast<int>(std::lround(collect_s * slot.rate_hz)));
}

// ---------------------------------------------------------------- devices

void Session::attach(const std::string& serial, std::shared_ptr<drivers::Device> device) {
  Slot* slot = find(serial);
  if (slot == nullptr || !device) return;
  slot->device = std::move(device);
  configure_slot(*slot);
  slot->last_seq.reset();
  if (state_ == SessionState::kPaused) {
    SessionEvent ev = new_event(EventType::kDeviceResumed);
    ev.device = slot->spec.id;
    emit(std::move(ev));
    resume_if_attached();
  }
}

void Session::detach(const std::string& serial) {
  Slot* slot = find(serial);
  if (slot == nullptr || !slot->device) return;
  slot->device.reset();
  if (is_terminal(state_)) return;
  const bool flashing = slot->phase == Phase::kVerifying || slot->phase == Phase::kWriting ||
                        slot->phase == Phase::kRestoring || slot->phase == Phase::kAwaitingDevice;
  SessionEvent ev = new_event(EventType::kDevicePaused);
  ev.device = slot->spec.id;
  ev.message = "device " + slot->spec.serial +
               (flashing ? " is gone during its flash write; its previous calibration is restored when it comes back"
                         : " is gone; the session resumes when it comes back");
  emit(std::move(ev));
  if (flashing) {
    // A running device request fails on its own; a verification cannot continue without samples.
    slot->commit->target_gone();
    return;
  }
  pause_if_detached();
}

void Session::pause_if_detached() {
  if (!collecting_phase() || state_ == SessionState::kPaused) return;
  resume_state_ = SessionState::kWaitingStill;
  reset_all_collections();
  set_state(SessionState::kPaused);
}

void Session::resume_if_attached() {
  const bool all = std::all_of(slots_.begin(), slots_.end(),
                               [](const Slot& s) { return s.device != nullptr || s.phase == Phase::kFinal; });
  if (!all) return;
  set_state(resume_state_);
  prompt_since_s_ = deps_.mono_s();
  last_prompted_ = -1;
  after_pose_change();
}

bool Session::collecting_phase() const {
  return state_ == SessionState::kWaitingStill || state_ == SessionState::kCollecting ||
         state_ == SessionState::kPaused || state_ == SessionState::kStarting;
}

void Session::reset_all_collections() {
  for (auto& s : slots_) {
    s.collecting = -1;
    s.acc = signal::BlockStats{};
    s.hold_pose = -1;
    s.retry_sent = false;
    if (s.detector) s.detector->reset_block();
    // Windows of poses not yet done by the whole group are stale after a pause.
    for (auto it = s.windows.begin(); it != s.windows.end();) {
      if (status_[static_cast<std::size_t>(it->first)] != PoseStatus::kDone) {
        it = s.windows.erase(it);
      } else {
        ++it;
      }
    }
  }
}

void Session::feed(const std::string& serial, std::span<const drivers::Sample> samples) {
  Slot* slot_ptr = find(serial);
  if (slot_ptr == nullptr || !slot_ptr->device) return;
  Slot& slot = *slot_ptr;
  if (slot.phase == Phase::kVerifying) {
    slot.commit->feed(samples);
    return;
  }
  for (const auto& s : samples) {
    if (slot.phase != Phase::kCollect) return;
    if (state_ != SessionState::kWaitingStill && state_ != SessionState::kCollecting) return;
    if ((s.flags & drivers::kSampleCalibrated) != 0) continue;
    // A short gap cannot hide a motion (the next blocks would show it), so only a gap longer
    // than one detector block invalidates the collection; a short one drops the partial block.
    const std::uint32_t gap = slot.last_seq ? s.seq - (*slot.last_seq + 1) : 0;
    if (gap != 0) slot.detector->reset_block();
    if (gap > static_cast<std::uint32_t>(slot.detector->block_samples())) {
      if (slot.collecting >= 0) {
        restart_collection(slot, "samples_lost",
                           "samples lost (sequence " + std::to_string(*slot.last_seq + 1) + " → " +
                               std::to_string(s.seq) + "); collection restarts");
      }
    }
    slot.last_seq = s.seq;
    slot.recent.push_back(s);
    if (slot.recent.size() > kMaxRawSamplesPerPose) slot.recent.pop_front();
    if (auto v = slot.detector->push(s)) {
      on_block(slot, *v);
      if (slot.phase != Phase::kCollect) return;
    }
  }
}

// ---------------------------------------------------------------- operator requests

Result<void> Session::confirm(std::optional<int> pose_index) {
  if (state_ != SessionState::kWaitingStill && state_ != SessionState::kCollecting) {
    return fail(ErrorCode::kState, "no pose is being collected");
  }
  if (pose_index && (*pose_index < 0 || static_cast<std::size_t>(*pose_index) >= status_.size() ||
                     status_[static_cast<std::size_t>(*pose_index)] != PoseStatus::kPending)) {
    return fail(ErrorCode::kInvalidArgument, "pose_index is not a pending pose");
  }
  for (auto& slot : slots_) {
    if (slot.phase != Phase::kCollect || slot.collecting >= 0) continue;
    if (!slot.last_still_mean) return fail(ErrorCode::kState, "device " + slot.spec.serial + " is not still");
  }
  for (auto& slot : slots_) {
    if (slot.phase != Phase::kCollect || slot.collecting >= 0 || !slot.last_still_mean) continue;
    // The operator vouches for the orientation: accept the named pose within twice the
    // tolerance, or the nearest pending pose within the tolerance.
    const double tol = options_.thresholds.pose_tolerance_deg * (pose_index ? 2.0 : 1.0);
    auto status = status_;
    if (pose_index) {
      for (std::size_t i = 0; i < status.size(); ++i) {
        if (static_cast<int>(i) != *pose_index && status[i] == PoseStatus::kPending) status[i] = PoseStatus::kSkipped;
      }
    }
    const auto c = classify_pose(*slot.last_still_mean, options_.plan, status, tol, 0.5 * slot.units_per_g);
    if (c.kind != Classification::Kind::kAccept) return fail(ErrorCode::kState, c.reason);
    slot.collecting = c.pose;
    slot.acc = signal::BlockStats{};
    if (state_ == SessionState::kWaitingStill) set_state(SessionState::kCollecting);
  }
  return {};
}

Result<void> Session::skip(int pose_index) {
  if (!collecting_phase()) return fail(ErrorCode::kState, "poses can only be skipped while collecting");
  if (pose_index < 0 || static_cast<std::size_t>(pose_index) >= status_.size() ||
      status_[static_cast<std::size_t>(pose_index)] != PoseStatus::kPending) {
    return fail(ErrorCode::kInvalidArgument, "pose_index is not a pending pose");
  }
  status_[static_cast<std::size_t>(pose_index)] = PoseStatus::kSkipped;
  for (auto& s : slots_) {
    s.windows.erase(pose_index);
    if (s.collecting == pose_index) {
      s.collecting = -1;
      s.acc = signal::BlockStats{};
    }
  }
  if (!stored(deps_.observer->on_pose_status(id_, pose_index, PoseStatus::kSkipped), "pose status")) {
    return fail(ErrorCode::kState, "the session stopped: the store failed");
  }
  SessionEvent ev = new_event(EventType::kPoseSkipped);
  ev.pose_index = pose_index;
  emit(std::move(ev));
  if (state_ == SessionState::kCollecting &&
      std::none_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.collecting >= 0; })) {
    set_state(SessionState::kWaitingStill);
  }
  if (state_ != SessionState::kPaused) after_pose_change();
  return {};
}

Result<void> Session::redo(int pose_index) {
  if (!collecting_phase()) return fail(ErrorCode::kState, "poses can only be redone while collecting");
  if (pose_index < 0 || static_cast<std::size_t>(pose_index) >= status_.size() ||
      status_[static_cast<std::size_t>(pose_index)] == PoseStatus::kPending) {
    return fail(ErrorCode::kInvalidArgument, "pose_index is not a completed or skipped pose");
  }
  status_[static_cast<std::size_t>(pose_index)] = PoseStatus::kPending;
  for (auto& s : slots_) {
    s.windows.erase(pose_index);
    if (s.hold_pose == pose_index) s.hold_pose = -1;
  }
  if (!stored(deps_.observer->on_pose_status(id_, pose_index, PoseStatus::kPending), "pose status")) {
    return fail(ErrorCode::kState, "the session stopped: the store failed");
  }
  SessionEvent ev = new_event(EventType::kPoseRedo);
  ev.pose_index = pose_index;
  emit(std::move(ev));
  if (state_ != SessionState::kPaused) prompt();
  return {};
}

void Session::abort(const std::string& reason) {
  if (is_terminal(state_)) return;
  abort_reason_ = reason;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    auto& s = slots_[i];
    // An unverified calibration does not stay: the flow restores the previous one.
    if (s.phase == Phase::kVerifying) s.commit->cancel("aborted during the verification pose");
    if (s.phase != Phase::kFinal) {
      if (!s.outcome.error) s.outcome.error = reason == "requested" ? "aborted" : "aborted: " + reason;
      s.phase = Phase::kFinal;
      s.outcome.final = true;
      // A failure is logged by the observer; the session is aborted either way.
      (void)deps_.observer->on_outcome(id_, s.outcome);
    }
  }
  finished_mono_s_ = deps_.mono_s();
  set_state(SessionState::kAborted);
  emit(new_event(EventType::kFinished));
  // A device lost while verifying stays unverified until it is back: the flow ends with the
  // restore pending (stored as the outcome; the service restores at the next attach).
  for (auto& s : slots_) {
    if (s.commit && s.commit->phase() == flash::CommitPhase::kAwaitingDevice) {
      auto flow = s.commit;
      flow->cancel("the session was aborted");
    }
  }
}

void Session::restore_done(const std::string& serial, const flash::RestoreReport& report) {
  Slot* slot = find(serial);
  // Also after an abort: the flow's outcome (restored or not) still goes to the store.
  if (slot != nullptr && slot->commit && slot->commit->phase() == flash::CommitPhase::kAwaitingDevice) {
    auto flow = slot->commit;  // finishing may drop the slot's reference
    flow->restore_done(report);
  }
}

// ---------------------------------------------------------------- store failures

bool Session::stored(const Result<void>& r, const char* what) {
  if (r) return true;
  store_failed("store_failed: " + std::string(what) + ": " + r.error().message);
  return false;
}

void Session::store_failed(const std::string& reason) {
  if (store_failing_) return;
  store_failing_ = true;  // from here on store errors are expected and change nothing
  if (is_terminal(state_)) return;
  for (auto& s : slots_) {
    // An unverified calibration does not stay: the flow restores the previous one.
    if (s.phase == Phase::kVerifying) s.commit->cancel(reason);
    if (s.phase != Phase::kFinal) {
      s.outcome.error = reason;
      s.phase = Phase::kFinal;
      s.outcome.final = true;
      (void)deps_.observer->on_outcome(id_, s.outcome);  // best effort: the store just failed
    }
  }
  finished_mono_s_ = deps_.mono_s();
  set_state(SessionState::kFailed);
  SessionEvent ev = new_event(EventType::kFinished);
  ev.message = reason;
  emit(std::move(ev));
  stopped_ = true;
}

// ---------------------------------------------------------------- events

void Session::set_state(SessionState s) {
  if (stopped_ || (s == state_ && s != SessionState::kStarting)) return;
  state_ = s;
  if (!stored(deps_.observer->on_state(id_, s, is_terminal(s) ? finished_mono_s_ - started_mono_s_ : 0.0),
              "session state")) {
    return;
  }
  emit(new_event(EventType::kState));
}

SessionEvent Session::new_event(EventType type) const {
  SessionEvent ev;
  ev.type = type;
  return ev;
}

void Session::emit(SessionEvent ev) {
  if (stopped_) return;  // store_failed() sent the last event
  ev.seq = ++seq_;
  ev.state = state_;
  ev.abort_reason = abort_reason_;
  ev.time_s = deps_.now_s();
  (void)stored(deps_.observer->on_event(id_, ev), "event");
}

void Session::emit_retry(const std::string& reason, const std::string& detail, int closest, double angle_deg) {
  SessionEvent ev = new_event(EventType::kRetry);
  const int pose = prompt_pose();
  if (pose >= 0) {
    ev.pose_index = pose;
    ev.prompt = prompt_view(pose);
  }
  Retry r;
  r.reason = reason;
  r.detail = detail;
  if (closest >= 0) r.closest_pose_index = closest;
  if (closest >= 0 && angle_deg > 0) r.angle_deg = angle_deg;
  ev.retry = std::move(r);
  emit(std::move(ev));
}

}  // namespace calib::session
