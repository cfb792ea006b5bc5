// SPDX-License-Identifier: MIT
// The session FSM's collection: still blocks → pose classification → collections that
// restart on motion, drift or lost samples → a pose done for the whole group; prompts and
// progress for the operator; the not-still timeout; the noise watch's findings (see session.hpp).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>

#include "calib/session/session.hpp"

namespace calib::session {
namespace {

std::string picture_for(const Eigen::Vector3d& up) {
  Eigen::Index axis = 0;
  up.cwiseAbs().maxCoeff(&axis);
  static constexpr const char* kNames[] = {"x", "y", "z"};
  return std::string(up[axis] >= 0 ? "+" : "-") + kNames[axis];
}

}  // namespace

void Session::on_block(Slot& slot, const signal::BlockVerdict& v) {
  slot.stillness = v.stillness;
  if (!v.still) {
    on_refused_block(slot, v.stats);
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
  if (slot.noise) slot.noise->still();
  const Eigen::Vector3d mean = v.stats.mean();
  slot.last_still_mean = mean;
  if (slot.collecting >= 0) {
    const double na = slot.acc.n;
    const double nb = v.stats.n;
    const Eigen::Vector3d sigma = slot.detector->noise().cwiseMax(1e-12) * std::sqrt(1.0 / na + 1.0 / nb);
    const Eigen::Vector3d drift = (mean - slot.acc.mean()).cwiseAbs();
    const Eigen::Vector3d limit = options_.drift_k * sigma;
    if ((drift.array() > limit.array()).any()) {
      restart_collection(slot, "moved_during_collection", "the orientation drifted during collection; hold it still");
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

void Session::on_refused_block(Slot& slot, const signal::BlockStats& block) {
  if (!slot.noise) return;
  const auto f = slot.noise->refused(block);
  if (!f) return;
  static constexpr const char* kAxes[] = {"x", "y", "z"};
  const double to_mps2 = options_.solve.g_mps2 / slot.units_per_g;
  const double noise_mps2 = f->noise_units[f->axis] * to_mps2;
  const double limit_mps2 = f->threshold_units * to_mps2;
  const double was_mps2 = slot.detector->ceiling() * to_mps2;
  if (f->kind == NoiseFinding::Kind::kAdapt) {
    slot.detector->adapt_to_noise(f->noise_units, f->threshold_units);
    SessionEvent ev = new_event(EventType::kLog);
    ev.device = slot.spec.id;
    ev.message = fmt::format(
        "device {}: measured noise σ {:.3f} m/s² ({:.1f} mg) on the {} axis while resting; still threshold raised "
        "from {:.3f} to {:.3f} m/s²",
        slot.spec.id, noise_mps2, noise_mps2 / solver::kMgMps2, kAxes[f->axis], was_mps2, limit_mps2);
    emit(std::move(ev));
    return;
  }
  SessionEvent ev = new_event(EventType::kRetry);
  const int pose = prompt_pose();
  if (pose >= 0) {
    ev.pose_index = pose;
    ev.prompt = prompt_view(pose);
  }
  Retry r;
  r.reason = "too_noisy";
  r.detail = fmt::format(
      "device {} is too noisy to tell still from moving: measured noise σ {:.3f} m/s² ({:.1f} mg) on the {} axis "
      "while resting, {:.1f}× of it is above the still limit {:.3f} m/s²; mount the sensor firmly, stop "
      "vibration nearby or lower its output rate/bandwidth, or raise thresholds.still_threshold_max_mps2",
      slot.spec.id, noise_mps2, noise_mps2 / solver::kMgMps2, kAxes[f->axis], options_.thresholds.still_factor,
      limit_mps2);
  r.noise_mps2 = noise_mps2;
  r.threshold_mps2 = limit_mps2;
  r.axis = kAxes[f->axis];
  ev.retry = std::move(r);
  ev.device = slot.spec.id;
  emit(std::move(ev));
}

void Session::restart_collection(Slot& slot, const std::string& reason_code, const std::string& detail) {
  const int pose = slot.collecting;
  slot.collecting = -1;
  slot.acc = signal::BlockStats{};
  last_prompted_ = prompt_pose();  // the screen goes back to the prompted pose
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
  if (pose != last_prompted_) {
    // The fixture rests in another pending pose than the one on screen: show what is collected.
    SessionEvent ev = new_event(EventType::kPrompt);
    ev.pose_index = pose;
    ev.prompt = prompt_view(pose);
    ev.message = "already in a pending pose: collecting " + options_.plan[static_cast<std::size_t>(pose)].label;
    last_prompted_ = pose;
    emit(std::move(ev));
  }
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
  // The window's samples are the recent ones within its time span (its blocks are contiguous:
  // a gap or a reset restarts the collection).
  auto& raw = slot.raw_windows[pose];
  raw.clear();
  for (const auto& s : slot.recent) {
    if (s.t_us >= slot.acc.t_first_us && s.t_us <= slot.acc.t_last_us) raw.push_back(s);
  }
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
  for (auto& s : slots_) {
    auto it = s.windows.find(pose);
    if (it == s.windows.end()) continue;
    const auto raw = s.raw_windows.find(pose);
    const std::span<const drivers::Sample> samples =
        raw == s.raw_windows.end() ? std::span<const drivers::Sample>{} : std::span<const drivers::Sample>(raw->second);
    if (!stored(deps_.observer->on_pose_window(id_, s.spec.serial, pose, it->second, samples), "pose window")) return;
    if (raw != s.raw_windows.end()) s.raw_windows.erase(raw);  // stored: memory stays bounded
  }
  if (!stored(deps_.observer->on_pose_status(id_, pose, PoseStatus::kDone), "pose status")) return;
  SessionEvent ev = new_event(EventType::kPoseDone);
  ev.pose_index = pose;
  ev.message =
      "pose " + std::to_string(pose + 1) + " (" + options_.plan[static_cast<std::size_t>(pose)].label + ") collected";
  emit(std::move(ev));
  if (state_ == SessionState::kCollecting &&
      std::none_of(slots_.begin(), slots_.end(), [](const Slot& s) { return s.collecting >= 0; })) {
    set_state(SessionState::kWaitingStill);
  }
  if (stopped_) return;
  prompt_since_s_ = deps_.mono_s();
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
  for (const auto& slot : slots_) {
    if (slot.phase == Phase::kCollect && slot.collecting >= 0 &&
        status_[static_cast<std::size_t>(slot.collecting)] == PoseStatus::kPending) {
      return slot.collecting;  // the pose being collected is the one on screen
    }
  }
  for (std::size_t i = 0; i < status_.size(); ++i) {
    if (status_[i] == PoseStatus::kPending) return static_cast<int>(i);
  }
  return -1;
}

Prompt Session::prompt_view(int pose) const {
  const auto& p = options_.plan[static_cast<std::size_t>(pose)];
  Prompt v;
  v.pose_index = pose;
  v.pose_count = options_.plan.size();
  v.target_gravity = p.up;
  v.label = p.label;
  v.picture = picture_for(p.up);
  for (std::size_t i = 0; i < status_.size(); ++i) {
    if (status_[i] == PoseStatus::kPending) v.pending.push_back(static_cast<int>(i));
  }
  double stillness = 1.0;
  double progress = 1.0;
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
    if (!v.measured_gravity && s.last_still_mean) v.measured_gravity = s.last_still_mean->normalized();
    if (matched < 0) matched = s.collecting >= 0 ? s.collecting : s.matched;
  }
  v.stillness = stillness;
  v.progress = std::clamp(progress, 0.0, 1.0);
  if (matched >= 0) v.matched_pose_index = matched;
  return v;
}

void Session::prompt() {
  const int pose = prompt_pose();
  if (pose < 0) return;
  SessionEvent ev = new_event(EventType::kPrompt);
  ev.pose_index = pose;
  ev.prompt = prompt_view(pose);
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
  SessionEvent ev = new_event(EventType::kProgress);
  ev.pose_index = pose;
  ev.prompt = prompt_view(pose);
  emit(std::move(ev));
}

void Session::tick() {
  const double now = deps_.mono_s();
  if ((state_ == SessionState::kWaitingStill || state_ == SessionState::kCollecting) &&
      options_.thresholds.pose_timeout_s > 0 && now - prompt_since_s_ > options_.thresholds.pose_timeout_s) {
    prompt_since_s_ = now;
    emit_retry("not_still_timeout",
               "no still, on-plan pose for " + std::to_string(options_.thresholds.pose_timeout_s) + " s", prompt_pose(),
               0.0);
  }
  for (auto& slot : slots_) {
    if (slot.commit) slot.commit->tick();
  }
}

}  // namespace calib::session
