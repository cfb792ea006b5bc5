// SPDX-License-Identifier: MIT
// Session registry: routing, restore, persistence and fan-out (see session_registry.hpp).
#include "session_registry.hpp"

#include <spdlog/spdlog.h>

#include "calib/runtime/clock.hpp"
#include "calib/session/options_codec.hpp"
#include "calib/solver/solve.hpp"
#include "event_json.hpp"

namespace calib::service {

std::shared_ptr<session::Session> SessionRegistry::create(const std::string& id, session::SessionOptions options,
                                                          std::vector<session::SlotSpec> slots) {
  session::SessionDeps deps;
  deps.executor = &ctx_.executor;
  deps.observer = this;
  deps.solve = [](std::span<const solver::PoseWindow> poses, const solver::SolveOptions& opt) {
    return solver::solve(poses, opt);
  };
  deps.now_s = runtime::wall_s;
  deps.mono_s = runtime::mono_s;
  auto s = std::make_shared<session::Session>(id, std::move(options), std::move(slots), std::move(deps));
  sessions_[id] = s;
  return s;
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
    s->start(std::move(st));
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

void SessionRegistry::tick() {
  for (auto& [id, s] : sessions_) {
    if (!session::is_terminal(s->state())) s->tick();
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
                                             const solver::PoseWindow& window) {
  return logged(ctx_.store.put_pose_window(session_id, serial, pose_index, window), "pose window");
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
  return logged(ctx_.store.put_result(session_id, outcome.serial, outcome_json(outcome)), "result");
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

Result<void> SessionRegistry::on_state(const std::string& session_id, session::SessionState state, double wall_s) {
  std::optional<double> wall;
  if (session::is_terminal(state)) wall = wall_s;
  return logged(ctx_.store.set_session_state(session_id, std::string(session::state_name(state)), wall),
                "session state");
}

}  // namespace calib::service
