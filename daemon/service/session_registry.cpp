// SPDX-License-Identifier: MIT
// Session registry: routing, restore, persistence and fan-out (see session_registry.hpp).
#include "session_registry.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>

#include "calib/flash/calibration_value.hpp"
#include "calib/runtime/clock.hpp"
#include "calib/session/options_codec.hpp"
#include "calib/solver/solve.hpp"
#include "event_json.hpp"

namespace calib::service {

std::shared_ptr<session::Session> SessionRegistry::create(const std::string& id, session::SessionOptions options,
                                                          std::vector<session::SlotSpec> slots) {
  session::SessionDeps deps;
  deps.executor = &ctx_.executor;
  deps.device_executor = [this](const std::string& serial) -> runtime::Executor& { return ctx_.lanes.lane(serial); };
  deps.device_return_wait_s = ctx_.limits.device_return_wait_s;
  deps.observer = this;
  deps.solve = [](std::span<const solver::PoseWindow> poses, const solver::SolveOptions& opt) {
    return solver::solve(poses, opt);
  };
  deps.now_s = runtime::wall_s;
  deps.mono_s = runtime::mono_s;
  auto s = std::make_shared<session::Session>(id, std::move(options), std::move(slots), std::move(deps));
  sessions_[id] = s;
  tracking_[id] = Tracking{};
  return s;
}

void SessionRegistry::set_owner_connection(const std::string& id, std::uint64_t client_id) {
  tracking_[id].owner_client = client_id;
}

void SessionRegistry::client_closed(std::uint64_t client_id) {
  // Deferred: the server calls this from inside a connection's close, and aborting emits
  // events to other connections.
  std::weak_ptr<bool> alive = alive_;
  ctx_.loop.post([this, alive, client_id] {
    if (alive.expired()) return;
    std::vector<std::shared_ptr<session::Session>> owned;
    for (const auto& [id, t] : tracking_) {
      if (t.owner_client != client_id) continue;
      auto s = find(id);
      if (s && !s->options().detach && !session::is_terminal(s->state())) owned.push_back(s);
    }
    for (const auto& s : owned) {
      abort_session(s, "client_disconnected", "the connection that started it closed");
    }
  });
}

void SessionRegistry::abort_session(const std::shared_ptr<session::Session>& s, const std::string& reason,
                                    const std::string& why) {
  spdlog::info("session {} aborted ({}): {}", s->id(), reason, why);
  s->abort(reason);
}

void SessionRegistry::touch(const std::string& id) {
  if (auto it = tracking_.find(id); it != tracking_.end()) it->second.last_progress = MonoClock::now();
}

std::optional<int> SessionRegistry::prompted_pose(const std::string& id) const {
  auto it = tracking_.find(id);
  return it == tracking_.end() ? std::nullopt : it->second.prompted;
}

std::optional<int> SessionRegistry::last_done_pose(const std::string& id) const {
  auto it = tracking_.find(id);
  if (it == tracking_.end() || it->second.done.empty()) return std::nullopt;
  return it->second.done.back();
}

std::shared_ptr<session::Session> SessionRegistry::find(const std::string& id) const {
  auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

std::shared_ptr<session::Session> SessionRegistry::active_of(const std::string& serial) const {
  for (const auto& [id, s] : sessions_) {
    if (!session::is_terminal(s->state()) && s->uses(serial)) return s;
  }
  return nullptr;
}

Result<int> SessionRegistry::restore() {
  auto rows = ctx_.store.unfinished_sessions();
  if (!rows) return std::unexpected(rows.error());
  int restored = 0;
  for (const auto& row : *rows) {
    auto options = session::decode_options(row.options, session::SessionOptions{}, session::OptionsSource::kStored);
    if (!options) {
      spdlog::error("session {}: cannot restore: {}: {}", row.id, options.error().parameter, options.error().reason);
      log_store_error(ctx_.store.set_session_state(row.id, "failed", std::nullopt), "mark unrestorable session");
      continue;
    }
    session::RestoredState st;
    st.status.assign(options->plan.size(), session::PoseStatus::kPending);
    if (auto ps = ctx_.store.pose_status(row.id)) {
      for (const auto& [pose, status] : *ps) {
        if (pose < 0 || static_cast<std::size_t>(pose) >= st.status.size()) continue;
        st.status[static_cast<std::size_t>(pose)] = status == "done"      ? session::PoseStatus::kDone
                                                    : status == "skipped" ? session::PoseStatus::kSkipped
                                                                          : session::PoseStatus::kPending;
      }
    }
    if (auto w = ctx_.store.pose_windows(row.id)) st.windows = std::move(*w);
    if (auto seq = ctx_.store.last_event_seq(row.id)) st.last_seq = *seq;
    st.created_s = row.created_s;
    std::vector<session::SlotSpec> slots;
    for (std::size_t i = 0; i < row.serials.size(); ++i) {
      slots.push_back({i < row.ids.size() ? row.ids[i] : row.serials[i], row.serials[i]});
    }
    auto s = create(row.id, std::move(*options), std::move(slots));
    for (const auto& serial : s->serials()) {
      if (const auto* d = ctx_.device(serial)) s->attach(serial, d->device);
    }
    for (std::size_t p = 0; p < st.status.size(); ++p) {
      if (st.status[p] == session::PoseStatus::kDone) tracking_[row.id].done.push_back(static_cast<int>(p));
    }
    s->start(std::move(st));
    if (!s->options().detach) {
      // Its owner's connection ended with the previous run: nobody can be driving it.
      abort_session(s, "client_disconnected", "its owner's connection did not survive the daemon restart");
      continue;
    }
    spdlog::info("session {} restored ({} poses done, state {})", row.id, s->poses_done(),
                 session::state_name(s->state()));
    ++restored;
  }
  return restored;
}

void SessionRegistry::attached(const pool::PoolDevice& d) {
  if (auto s = active_of(d.serial)) s->attach(d.serial, d.device);
}

void SessionRegistry::detached(const std::string& serial) {
  if (auto s = active_of(serial)) s->detach(serial);
}

void SessionRegistry::samples(const std::string& serial, std::span<const drivers::Sample> samples) {
  if (auto s = active_of(serial)) s->feed(serial, samples);
}

void SessionRegistry::restore_done(const std::string& serial, const flash::RestoreReport& report) {
  // Every session of this run that used the device: an aborted one's flow may still wait.
  std::vector<std::shared_ptr<session::Session>> users;
  for (const auto& [id, s] : sessions_) {
    if (s->uses(serial)) users.push_back(s);
  }
  for (const auto& s : users) s->restore_done(serial, report);
}

void SessionRegistry::tick() {
  const auto now = MonoClock::now();
  std::vector<std::shared_ptr<session::Session>> idle;
  for (auto& [id, s] : sessions_) {
    if (session::is_terminal(s->state())) continue;
    s->tick();
    const auto st = s->state();
    const bool collecting = st == session::SessionState::kStarting || st == session::SessionState::kWaitingStill ||
                            st == session::SessionState::kCollecting || st == session::SessionState::kPaused;
    const auto it = tracking_.find(id);
    if (!collecting || it == tracking_.end()) continue;
    if (std::chrono::duration<double>(now - it->second.last_progress).count() > s->options().idle_timeout_s) {
      idle.push_back(s);
    }
  }
  for (const auto& s : idle) {
    if (session::is_terminal(s->state())) continue;
    abort_session(s, "idle_timeout",
                  "no progress for " + std::to_string(static_cast<long long>(s->options().idle_timeout_s)) + " s");
  }
}

void SessionRegistry::add_subscriber(const std::string& session_id, const ReplyPtr& reply) {
  const auto token = next_token_++;
  subscribers_[session_id].push_back({token, reply});
  std::weak_ptr<bool> alive = alive_;
  reply->on_close([this, alive, session_id, token] {
    if (alive.expired()) return;
    auto it = subscribers_.find(session_id);
    if (it == subscribers_.end()) return;
    std::erase_if(it->second, [token](const Subscriber& s) { return s.token == token; });
  });
}

Result<void> SessionRegistry::on_event(const std::string& session_id, const session::SessionEvent& event) {
  using session::EventType;
  if (auto t = tracking_.find(session_id); t != tracking_.end()) {
    auto& track = t->second;
    const int pose = event.pose_index.value_or(-1);
    switch (event.type) {
      case EventType::kPrompt:
      case EventType::kProgress:
        if (event.pose_index) track.prompted = event.pose_index;  // the pose on the operator's screen
        break;
      case EventType::kPoseDone:
        std::erase(track.done, pose);
        track.done.push_back(pose);
        track.last_progress = MonoClock::now();
        break;
      case EventType::kPoseRedo:
        std::erase(track.done, pose);
        track.last_progress = MonoClock::now();
        break;
      case EventType::kRetry:
      case EventType::kLog:
      case EventType::kDevicePaused:
        break;  // activity, not progress
      case EventType::kState: {
        const auto st = event.state;
        const bool progress = st != session::SessionState::kWaitingStill && st != session::SessionState::kCollecting &&
                              st != session::SessionState::kPaused;
        if (progress) track.last_progress = MonoClock::now();
        break;
      }
      default:
        track.last_progress = MonoClock::now();
        break;
    }
  }
  const nlohmann::json j = event_json(session_id, event);
  // An event the store could not hold still goes out: the session stops on it (store_failed)
  // and its subscribers must hear why.
  auto stored = logged(ctx_.store.add_event(session_id, event.seq, j), "event");
  auto it = subscribers_.find(session_id);
  if (it == subscribers_.end()) return stored;
  const bool last = event.type == session::EventType::kFinished;
  auto subs = it->second;  // a reply may close and unsubscribe while we iterate
  for (auto& sub : subs) {
    if (sub.reply->open()) sub.reply->reply({{"event", j}}, !last);
  }
  if (last) subscribers_.erase(session_id);
  return stored;
}

Result<void> SessionRegistry::on_pose_window(const std::string& session_id, const std::string& serial, int pose_index,
                                             const solver::PoseWindow& window, std::span<const drivers::Sample> raw) {
  if (auto ok = logged(ctx_.store.put_pose_window(session_id, serial, pose_index, window), "pose window"); !ok) {
    return ok;
  }
  if (raw.empty()) return {};
  // [t_us, x, y, z, temp_c or null] per sample, input units (store.hpp, pose_samples).
  nlohmann::json rows = nlohmann::json::array();
  for (const auto& s : raw) {
    rows.push_back(
        {s.t_us, s.accel[0], s.accel[1], s.accel[2],
         (s.flags & drivers::kSampleHasTemp) != 0 ? nlohmann::json(s.temp_centi_c / 100.0) : nlohmann::json(nullptr)});
  }
  return logged(ctx_.store.put_pose_samples(session_id, serial, pose_index, rows), "pose samples");
}

Result<void> SessionRegistry::on_pose_status(const std::string& session_id, int pose_index,
                                             session::PoseStatus status) {
  const char* text = status == session::PoseStatus::kDone      ? "done"
                     : status == session::PoseStatus::kSkipped ? "skipped"
                                                               : "pending";
  if (status == session::PoseStatus::kPending) {
    if (auto ok = logged(ctx_.store.delete_pose_windows(session_id, pose_index), "redo pose"); !ok) return ok;
  }
  return logged(ctx_.store.set_pose_status(session_id, pose_index, text), "pose status");
}

Result<void> SessionRegistry::on_outcome(const std::string& session_id, const session::DeviceOutcome& outcome) {
  nlohmann::json j = outcome_json(outcome);
  if (auto s = find(session_id); s && s->abort_reason()) j["abort_reason"] = *s->abort_reason();
  return logged(ctx_.store.put_result(session_id, outcome.serial, j), "result");
}

Result<void> SessionRegistry::on_flash_begin(const std::string& session_id, const std::string& serial,
                                             std::uint32_t uid) {
  return logged(ctx_.store.begin_flash_write(session_id, serial, uid, runtime::wall_s()), "flash write begins");
}

Result<void> SessionRegistry::on_flash_write(const std::string& session_id, const std::string& serial,
                                             std::uint32_t uid, std::optional<std::uint32_t> old_generation,
                                             std::optional<std::uint32_t> new_generation, const std::string& text) {
  return logged(
      ctx_.store.add_flash_write({session_id, serial, uid, runtime::wall_s(), old_generation, new_generation, text}),
      "flash write audit");
}

Result<void> SessionRegistry::on_restore_pending(const std::string& session_id, const std::string& serial,
                                                 std::uint32_t uid, const flash::LostRecord& lost) {
  return restores_.lost(session_id, serial, uid, lost);
}

Result<void> SessionRegistry::on_host_calibration(const std::string& serial, const flash::HostCalibration& host) {
  return logged(ctx_.store.put_host_calibration(serial, flash::host_calibration_json(host)), "host calibration");
}

Result<void> SessionRegistry::on_archive(const std::string& session_id, const std::string& serial,
                                         const drivers::CalibrationState& active) {
  nlohmann::json record = {{"calibration", flash::calibration_json(active)}, {"location", active.location}};
  return logged(ctx_.store.archive_calibration(session_id, serial, runtime::wall_s(), record),
                "archive of the active calibration");
}

Result<void> SessionRegistry::on_state(const std::string& session_id, session::SessionState state, double wall_s) {
  std::optional<double> wall;
  if (session::is_terminal(state)) wall = wall_s;
  return logged(ctx_.store.set_session_state(session_id, std::string(session::state_name(state)), wall),
                "session state");
}

}  // namespace calib::service
