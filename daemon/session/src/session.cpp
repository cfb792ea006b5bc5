// The per-fixture pose FSM: collection, solve, write-back and verification per device
// (the states, transitions and failure handling are described in session.hpp).
#include "calib/session/session.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/device_commit_target.hpp"

namespace calib::session {
namespace {

nlohmann::json vec_json(const Eigen::Vector3d& v) { return nlohmann::json::array({v.x(), v.y(), v.z()}); }

std::string picture_for(const Eigen::Vector3d& up) {
  Eigen::Index axis = 0;
  up.cwiseAbs().maxCoeff(&axis);
  static constexpr const char* kNames[] = {"x", "y", "z"};
  return std::string(up[axis] >= 0 ? "+" : "-") + kNames[axis];
}

std::string error_text(const Error& e) {
  return std::string(error_code_name(e.code)) + ": " + e.message;
}

}  // namespace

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
}

void Session::start(std::optional<RestoredState> restored) {
  if (restored) {
    if (restored->status.size() == status_.size()) status_ = restored->status;
    seq_ = restored->last_seq;
    created_s_ = restored->created_s;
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
    nlohmann::json ev = new_event("log");
    ev["message"] = "session restored after a daemon restart with " + std::to_string(poses_done()) +
                    " completed poses";
    emit(std::move(ev));
  }
  prompt_since_s_ = deps_.now_s();
  resume_state_ = SessionState::kWaitingStill;
  const bool all_attached = std::all_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.device != nullptr; });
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
  return finished_s_ - created_s_;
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
  // The still time that qualifies a pose is part of its collection (no added latency).
  const double collect_s = std::max(options_.collect_s, options_.thresholds.still_s);
  slot.collect_samples = std::max(slot.detector->block_samples(),
                                  static_cast<int>(std::lround(collect_s * slot.rate_hz)));
}

// ---------------------------------------------------------------- devices

void Session::attach(const std::string& serial, std::shared_ptr<drivers::Device> device) {
  Slot* slot = find(serial);
  if (slot == nullptr || !device) return;
  slot->device = std::move(device);
  configure_slot(*slot);
  slot->last_seq.reset();
  if (state_ == SessionState::kPaused) {
    nlohmann::json ev = new_event("device_resumed");
    ev["device"] = slot->spec.id;
    emit(std::move(ev));
    resume_if_attached();
  }
}

void Session::detach(const std::string& serial) {
  Slot* slot = find(serial);
  if (slot == nullptr || !slot->device) return;
  slot->device.reset();
  if (is_terminal(state_)) return;
  nlohmann::json ev = new_event("device_paused");
  ev["device"] = slot->spec.id;
  ev["message"] = "device " + slot->spec.serial + " is gone; the session resumes when it comes back";
  emit(std::move(ev));
  if (slot->phase == Phase::kVerifying || slot->phase == Phase::kWriting || slot->phase == Phase::kRestoring) {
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
  const bool all = std::all_of(slots_.begin(), slots_.end(), [](const Slot& s) {
    return s.device != nullptr || s.phase == Phase::kFinal;
  });
  if (!all) return;
  set_state(resume_state_);
  prompt_since_s_ = deps_.now_s();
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

void Session::feed(const std::string& serial, std::span<const proto::Sample> samples) {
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
    if ((s.flags & proto::kSampleCalibrated) != 0) continue;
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
    if (auto v = slot.detector->push(s)) {
      on_block(slot, *v);
      if (slot.phase != Phase::kCollect) return;
    }
  }
}

// ---------------------------------------------------------------- collection

void Session::on_block(Slot& slot, const signal::BlockVerdict& v) {
  slot.stillness = v.stillness;
  if (!v.still) {
    slot.last_still_mean.reset();
    slot.matched = -1;
    if (slot.collecting >= 0) {
      restart_collection(slot, "moved_during_collection", "the fixture moved during collection; hold it still");
    }
    slot.hold_pose = -1;
    slot.retry_sent = false;
    progress(slot, v.stats.t_last_us);
    return;
  }
  const Eigen::Vector3d mean = v.stats.mean();
  slot.last_still_mean = mean;
  if (slot.collecting >= 0) {
    const double na = slot.acc.n;
    const double nb = v.stats.n;
    const Eigen::Vector3d sigma = slot.detector->noise().cwiseMax(1e-12) * std::sqrt(1.0 / na + 1.0 / nb);
    const Eigen::Vector3d drift = (mean - slot.acc.mean()).cwiseAbs();
    const Eigen::Vector3d limit = options_.drift_k * sigma;
    if ((drift.array() > limit.array()).any()) {
      restart_collection(slot, "moved_during_collection",
                         "the orientation drifted during collection; hold it still");
    } else {
      slot.acc.merge(v.stats);
      if (slot.acc.n >= slot.collect_samples) {
        finish_collection(slot);
      } else {
        progress(slot, v.stats.t_last_us);
      }
      return;
    }
  }
  // Not collecting: classify this still block.
  const double tol = options_.thresholds.pose_tolerance_deg;
  const auto c = classify_pose(mean, options_.plan, status_, tol, 0.5 * slot.units_per_g);
  slot.matched = c.kind == Classification::Kind::kAccept ? c.pose : -1;
  if (c.kind == Classification::Kind::kAccept) {
    if (slot.windows.contains(c.pose)) {
      progress(slot, v.stats.t_last_us);  // collected already, waiting for the other devices
      return;
    }
    // Devices on one fixture must agree on the pose.
    for (const auto& other : slots_) {
      if (&other == &slot || other.phase != Phase::kCollect) continue;
      if (other.collecting >= 0 && other.collecting != c.pose) {
        if (!slot.retry_sent) {
          emit_retry("devices_disagree",
                     "device " + slot.spec.serial + " reads pose " + std::to_string(c.pose) + " but " +
                         other.spec.serial + " reads pose " + std::to_string(other.collecting),
                     c.pose, c.angle_deg);
          slot.retry_sent = true;
        }
        return;
      }
    }
    start_collection(slot, c.pose, v.stats);
    return;
  }
  if (c.kind == Classification::Kind::kAlreadyDone && c.pose == slot.hold_pose) {
    progress(slot, v.stats.t_last_us);
    return;  // still where the last pose was collected: the rig has not moved yet
  }
  if (!slot.retry_sent) {
    const char* reason = c.kind == Classification::Kind::kAlreadyDone ? "already_done" : "off_plan";
    emit_retry(reason, c.reason, c.pose, c.angle_deg);
    slot.retry_sent = true;
  }
  progress(slot, v.stats.t_last_us);
}

void Session::restart_collection(Slot& slot, const std::string& reason_code, const std::string& detail) {
  const int pose = slot.collecting;
  slot.collecting = -1;
  slot.acc = signal::BlockStats{};
  emit_retry(reason_code, detail, pose, 0.0);
  if (std::none_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.collecting >= 0; }) &&
      state_ == SessionState::kCollecting) {
    set_state(SessionState::kWaitingStill);
  }
}

void Session::start_collection(Slot& slot, int pose, const signal::BlockStats& first) {
  slot.collecting = pose;
  slot.acc = first;
  slot.retry_sent = false;
  if (state_ == SessionState::kWaitingStill) set_state(SessionState::kCollecting);
  if (slot.acc.n >= slot.collect_samples) finish_collection(slot);
}

void Session::finish_collection(Slot& slot) {
  const int pose = slot.collecting;
  solver::PoseWindow w;
  w.mean = slot.acc.mean();
  w.cov = slot.acc.cov();
  w.n = slot.acc.n;
  w.temp_c = slot.acc.temp_c();
  w.t_start_s = static_cast<double>(slot.acc.t_first_us) * 1e-6;
  w.t_end_s = static_cast<double>(slot.acc.t_last_us) * 1e-6;
  w.gravity_dir = options_.plan[static_cast<std::size_t>(pose)].up;
  slot.windows[pose] = w;
  slot.collecting = -1;
  slot.acc = signal::BlockStats{};
  slot.hold_pose = pose;
  check_pose_complete(pose);
}

void Session::check_pose_complete(int pose) {
  for (const auto& s : slots_) {
    if (s.phase != Phase::kCollect) continue;
    if (!s.windows.contains(pose)) return;
  }
  status_[static_cast<std::size_t>(pose)] = PoseStatus::kDone;
  for (const auto& s : slots_) {
    auto it = s.windows.find(pose);
    if (it != s.windows.end()) deps_.observer->on_pose_window(id_, s.spec.serial, pose, it->second);
  }
  deps_.observer->on_pose_status(id_, pose, PoseStatus::kDone);
  nlohmann::json ev = new_event("pose_done");
  ev["pose_index"] = pose;
  ev["message"] = "pose " + std::to_string(pose) + " (" + options_.plan[static_cast<std::size_t>(pose)].label +
                  ") collected";
  emit(std::move(ev));
  if (state_ == SessionState::kCollecting &&
      std::none_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.collecting >= 0; })) {
    set_state(SessionState::kWaitingStill);
  }
  prompt_since_s_ = deps_.now_s();
  after_pose_change();
}

void Session::after_pose_change() {
  if (std::find(status_.begin(), status_.end(), PoseStatus::kPending) == status_.end()) {
    begin_solve();
    return;
  }
  prompt();
}

int Session::prompt_pose() const {
  for (std::size_t i = 0; i < status_.size(); ++i) {
    if (status_[i] == PoseStatus::kPending) return static_cast<int>(i);
  }
  return -1;
}

nlohmann::json Session::prompt_json(int pose) const {
  const auto& p = options_.plan[static_cast<std::size_t>(pose)];
  nlohmann::json pending = nlohmann::json::array();
  for (std::size_t i = 0; i < status_.size(); ++i) {
    if (status_[i] == PoseStatus::kPending) pending.push_back(i);
  }
  double stillness = 1.0;
  double progress = 1.0;
  std::optional<Eigen::Vector3d> measured;
  int matched = -1;
  for (const auto& s : slots_) {
    if (s.phase != Phase::kCollect) continue;
    stillness = std::min(stillness, s.stillness);
    double frac = 0.0;
    if (s.collecting >= 0) {
      frac = static_cast<double>(s.acc.n) / s.collect_samples;
    } else if (s.hold_pose >= 0 || (s.matched >= 0 && s.windows.contains(s.matched))) {
      frac = 1.0;
    }
    progress = std::min(progress, frac);
    if (!measured && s.last_still_mean) measured = s.last_still_mean->normalized();
    if (matched < 0) matched = s.collecting >= 0 ? s.collecting : s.matched;
  }
  nlohmann::json j = {{"pose_index", pose},
                      {"pose_count", options_.plan.size()},
                      {"target_gravity", vec_json(p.up)},
                      {"label", p.label},
                      {"picture", picture_for(p.up)},
                      {"pending", pending},
                      {"stillness", stillness},
                      {"progress", std::clamp(progress, 0.0, 1.0)}};
  j["measured_gravity"] = measured ? vec_json(*measured) : nlohmann::json(nullptr);
  j["matched_pose_index"] = matched >= 0 ? nlohmann::json(matched) : nlohmann::json(nullptr);
  return j;
}

void Session::prompt() {
  const int pose = prompt_pose();
  if (pose < 0) return;
  nlohmann::json ev = new_event("prompt");
  ev["pose_index"] = pose;
  ev["prompt"] = prompt_json(pose);
  last_prompted_ = pose;
  emit(std::move(ev));
}

void Session::progress(const Slot& slot, std::uint64_t t_us) {
  // One progress stream per session: driven by the first device, at most 4 per second.
  if (&slot != &slots_.front() && slots_.front().device) return;
  if (last_progress_us_ != 0 && t_us < last_progress_us_ + 250000 && t_us >= last_progress_us_) return;
  last_progress_us_ = t_us;
  const int pose = prompt_pose();
  if (pose < 0) return;
  nlohmann::json ev = new_event("progress");
  ev["pose_index"] = pose;
  ev["prompt"] = prompt_json(pose);
  emit(std::move(ev));
}

void Session::tick() {
  const double now = deps_.now_s();
  if ((state_ == SessionState::kWaitingStill || state_ == SessionState::kCollecting) &&
      options_.thresholds.pose_timeout_s > 0 && now - prompt_since_s_ > options_.thresholds.pose_timeout_s) {
    prompt_since_s_ = now;
    emit_retry("not_still_timeout",
               "no still, on-plan pose for " + std::to_string(options_.thresholds.pose_timeout_s) + " s",
               prompt_pose(), 0.0);
  }
  for (auto& slot : slots_) {
    if (slot.commit) slot.commit->tick();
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
  deps_.observer->on_pose_status(id_, pose_index, PoseStatus::kSkipped);
  nlohmann::json ev = new_event("pose_skipped");
  ev["pose_index"] = pose_index;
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
  deps_.observer->on_pose_status(id_, pose_index, PoseStatus::kPending);
  nlohmann::json ev = new_event("pose_redo");
  ev["pose_index"] = pose_index;
  emit(std::move(ev));
  if (state_ != SessionState::kPaused) prompt();
  return {};
}

void Session::abort() {
  if (is_terminal(state_)) return;
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    auto& s = slots_[i];
    // An unverified calibration does not stay: the flow restores the previous one.
    if (s.phase == Phase::kVerifying) s.commit->cancel("aborted during the verification pose");
    if (s.phase != Phase::kFinal) {
      if (!s.outcome.error) s.outcome.error = "aborted";
      s.phase = Phase::kFinal;
      s.outcome.final = true;
      deps_.observer->on_outcome(id_, s.outcome);
    }
  }
  finished_s_ = deps_.now_s();
  set_state(SessionState::kAborted);
  emit(new_event("finished"));
}

// ---------------------------------------------------------------- solve, write, verify

void Session::begin_solve() {
  set_state(SessionState::kSolving);
  for (std::size_t i = 0; i < slots_.size(); ++i) {
    auto& slot = slots_[i];
    if (slot.phase != Phase::kCollect) continue;
    slot.phase = Phase::kSolving;
    std::vector<solver::PoseWindow> windows;
    for (std::size_t p = 0; p < status_.size(); ++p) {
      if (status_[p] != PoseStatus::kDone) continue;
      auto it = slot.windows.find(static_cast<int>(p));
      if (it != slot.windows.end()) windows.push_back(it->second);
    }
    solver::SolveOptions opt = options_.solve;
    opt.nominal_units_per_g = slot.units_per_g;
    if (slot.device) {
      const auto& caps = slot.device->capabilities();
      opt.range_units = caps.range_g * caps.counts_per_g;
    }
    auto solve = deps_.solver.solve;
    std::weak_ptr<Session> weak = weak_from_this();
    deps_.executor->submit([weak, i, solve, windows = std::move(windows), opt]() -> runtime::Continuation {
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
  nlohmann::json ev = new_event("solved");
  ev["device"] = slot.spec.id;
  if (!result) {
    slot.outcome.error = "solve: " + error_text(result.error());
    ev["outcome"] = outcome_json(slot.outcome);
    emit(std::move(ev));
    finalize(i);
    return;
  }
  slot.outcome.result = std::move(*result);
  slot.phase = Phase::kSolved;
  ev["outcome"] = outcome_json(slot.outcome);
  emit(std::move(ev));
  if (!slot.outcome.result->accepted) {
    std::string why;
    for (const auto& r : slot.outcome.result->reasons) why += (why.empty() ? "" : "; ") + r.code + ": " + r.detail;
    slot.outcome.error = "not accepted: " + (why.empty() ? std::string("solver verdict") : why);
    finalize(i);
    return;
  }
  if (!options_.write) {
    finalize(i);
    return;
  }
  begin_write(i);
}

void Session::begin_write(std::size_t i) {
  auto& slot = slots_[i];
  if (!slot.device) {
    slot.outcome.error = "write: device unplugged before the write; nothing written";
    finalize(i);
    return;
  }
  auto value = flash::calibration_from_result(*slot.outcome.result, static_cast<std::uint64_t>(deps_.now_s()));
  if (!value) {
    slot.outcome.error = "write failed at stage: " + error_text(value.error()) + "; nothing written";
    finalize(i);
    return;
  }
  slot.phase = Phase::kWriting;
  if (state_ == SessionState::kSolving) set_state(SessionState::kWriting);
  flash::CommitRequest request;
  request.value = std::move(*value);
  request.result = *slot.outcome.result;
  request.verify.enabled = options_.verify;
  request.verify.rate_hz = slot.rate_hz;
  request.verify.verify_s = options_.verify_s;
  request.verify.block_s = options_.block_s;
  request.verify.still_factor = options_.thresholds.still_factor;
  request.verify.still_ceiling_mps2 = options_.thresholds.still_threshold_mps2;
  request.verify.timeout_s = options_.verify_timeout_s;
  std::weak_ptr<Session> weak = weak_from_this();
  const std::string serial = slot.spec.serial;
  flash::CommitCallbacks callbacks;
  callbacks.now_s = deps_.now_s;
  callbacks.audit = [weak, serial](const flash::AuditEntry& a) {
    if (auto self = weak.lock()) {
      self->deps_.observer->on_flash_write(self->id_, serial, self->options_.uid, a.old_generation, a.new_generation,
                                           a.text);
    }
  };
  callbacks.phase = [weak, i](flash::CommitPhase p, const flash::CommitOutcome& o) {
    if (auto self = weak.lock()) self->on_commit_phase(i, p, o);
  };
  callbacks.done = [weak, i](const flash::CommitOutcome& o) {
    if (auto self = weak.lock()) self->on_commit_done(i, o);
  };
  slot.commit = std::make_shared<flash::CommitFlow>(std::make_shared<flash::DeviceCommitTarget>(slot.device),
                                                    *deps_.executor, std::move(request), std::move(callbacks));
  slot.commit->start();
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
  if (phase != flash::CommitPhase::kVerifying) return;
  slot.phase = Phase::kVerifying;
  apply_commit(slot.outcome, o);
  emit_outcome_event("written", slot);
  slot.written_reported = true;
  set_state(SessionState::kVerifying);
  nlohmann::json p = new_event("log");
  p["device"] = slot.spec.id;
  p["message"] = "verification pose: hold the fixture still";
  emit(std::move(p));
}

void Session::on_commit_done(std::size_t i, const flash::CommitOutcome& o) {
  auto& slot = slots_[i];
  apply_commit(slot.outcome, o);
  if (!o.ok()) {
    const bool at_write = o.failure->step != flash::CommitStep::kOutput && o.failure->step != flash::CommitStep::kVerify;
    slot.outcome.error = (at_write ? "write failed at " : "") + o.error_text();
  } else if (!o.note.empty()) {
    slot.outcome.error = o.note;
  }
  if (is_terminal(state_)) {
    deps_.observer->on_outcome(id_, slot.outcome);  // aborted meanwhile: the store gets the final state
    return;
  }
  emit_outcome_event(slot.written_reported ? "verified" : "written", slot);
  finalize(i);
}

void Session::emit_outcome_event(std::string_view type, const Slot& slot) {
  nlohmann::json ev = new_event(type);
  ev["device"] = slot.spec.id;
  ev["outcome"] = outcome_json(slot.outcome);
  emit(std::move(ev));
}

void Session::finalize(std::size_t i) {
  auto& slot = slots_[i];
  slot.phase = Phase::kFinal;
  slot.outcome.final = true;
  deps_.observer->on_outcome(id_, slot.outcome);
  if (is_terminal(state_)) return;
  nlohmann::json ev = new_event("device_done");
  ev["device"] = slot.spec.id;
  ev["outcome"] = outcome_json(slot.outcome);
  emit(std::move(ev));
  maybe_finish();
}

void Session::maybe_finish() {
  if (!std::all_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.phase == Phase::kFinal; })) {
    // Report the most advanced step still running.
    bool verifying = false;
    bool writing = false;
    for (const auto& s : slots_) {
      verifying = verifying || s.phase == Phase::kVerifying || s.phase == Phase::kRestoring;
      writing = writing || s.phase == Phase::kWriting;
    }
    if (verifying && state_ != SessionState::kVerifying) set_state(SessionState::kVerifying);
    else if (!verifying && writing && state_ != SessionState::kWriting) set_state(SessionState::kWriting);
    return;
  }
  const bool any_ok = std::any_of(slots_.begin(), slots_.end(), [](const Slot& s) { return !s.outcome.error; });
  finished_s_ = deps_.now_s();
  set_state(any_ok ? SessionState::kDone : SessionState::kFailed);
  emit(new_event("finished"));
}

// ---------------------------------------------------------------- events

void Session::set_state(SessionState s) {
  if (s == state_ && s != SessionState::kStarting) return;
  state_ = s;
  deps_.observer->on_state(id_, s, is_terminal(s) ? finished_s_ - created_s_ : 0.0);
  emit(new_event("state"));
}

nlohmann::json Session::new_event(std::string_view type) {
  return {{"session", id_}, {"type", type}};
}

void Session::emit(nlohmann::json ev) {
  ev["seq"] = ++seq_;
  ev["state"] = state_name(state_);
  ev["time_s"] = deps_.now_s();
  deps_.observer->on_event(id_, ev);
}

void Session::emit_retry(const std::string& reason, const std::string& detail, int closest, double angle_deg) {
  nlohmann::json ev = new_event("retry");
  const int pose = prompt_pose();
  if (pose >= 0) {
    ev["pose_index"] = pose;
    ev["prompt"] = prompt_json(pose);
  }
  nlohmann::json r = {{"reason", reason}, {"detail", detail}};
  r["closest_pose_index"] = closest >= 0 ? nlohmann::json(closest) : nlohmann::json(nullptr);
  r["angle_deg"] = closest >= 0 && angle_deg > 0 ? nlohmann::json(angle_deg) : nlohmann::json(nullptr);
  ev["retry"] = r;
  emit(std::move(ev));
}

nlohmann::json Session::outcome_json(const DeviceOutcome& o) const {
  nlohmann::json j = {{"id", o.id}, {"serial", o.serial}, {"written", o.written}, {"verified", o.verified}};
  j["result"] = o.result && deps_.solver.to_json ? deps_.solver.to_json(*o.result) : nlohmann::json(nullptr);
  j["generation"] = o.generation ? nlohmann::json(*o.generation) : nlohmann::json(nullptr);
  j["previous_generation"] = o.previous_generation ? nlohmann::json(*o.previous_generation) : nlohmann::json(nullptr);
  j["error"] = o.error ? nlohmann::json(*o.error) : nlohmann::json(nullptr);
  if (o.written) {
    j["verify_error_mps2"] = o.verify_error_mps2;
    j["verify_tolerance_mps2"] = o.verify_tolerance_mps2;
  }
  return j;
}

}  // namespace calib::session
