// SPDX-License-Identifier: MIT
// The event log of the store: append with progress coalescing, replay, and the retention
// policy for progress rows (see store.hpp, docs/operations.md §retention).
#include <sqlite3.h>

#include <chrono>

#include "calib/store/store.hpp"
#include "sqlite_stmt.hpp"

namespace calib::store {

using detail::parse_json;
using detail::Stmt;

Result<void> Store::add_event(const std::string& session, std::uint64_t seq, const nlohmann::json& event) {
  if (auto ok = writable(); !ok) return ok;
  const bool progress = event.is_object() && event.value("type", "") == "progress";
  const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  if (progress && options_.progress_interval_s > 0) {
    // Coalescing: a progress event only says how far the current collection got, which the
    // next one says again. Within the interval it replaces the session's last row when that
    // row is a progress event, so the rows grow at most once per interval and the last
    // stored seq stays the last one sent (a restored session numbers on from it).
    auto it = coalescing_.find(session);
    if (it != coalescing_.end() && now - it->second.since_s < options_.progress_interval_s) {
      Stmt u(db_, "UPDATE events SET seq=?3, event=?4 WHERE session=?1 AND seq=?2");
      u.text(1, session).integer(2, static_cast<std::int64_t>(it->second.seq));
      u.integer(3, static_cast<std::int64_t>(seq)).text(4, event.dump());
      if (auto ok = u.run(); !ok) return ok;
      it->second.seq = seq;
      return {};
    }
  }
  Stmt s(db_, "INSERT OR REPLACE INTO events(session,seq,event) VALUES(?1,?2,?3)");
  s.text(1, session).integer(2, static_cast<std::int64_t>(seq)).text(3, event.dump());
  if (auto ok = s.run(); !ok) return ok;
  if (progress) {
    coalescing_[session] = {seq, now};
  } else {
    coalescing_.erase(session);  // the next progress event starts a new row
  }
  return {};
}

Result<std::vector<nlohmann::json>> Store::events(const std::string& session, std::uint64_t after_seq) {
  Stmt s(db_, "SELECT event FROM events WHERE session=?1 AND seq>?2 ORDER BY seq");
  if (!s.ok()) return s.error("prepare");
  s.text(1, session).integer(2, static_cast<std::int64_t>(after_seq));
  std::vector<nlohmann::json> out;
  while (s.step() == SQLITE_ROW) {
    auto j = parse_json(s.col_text(0));
    if (!j) return std::unexpected(j.error());
    out.push_back(std::move(*j));
  }
  return out;
}

Result<std::uint64_t> Store::last_event_seq(const std::string& session) {
  Stmt s(db_, "SELECT COALESCE(MAX(seq),0) FROM events WHERE session=?1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, session);
  if (s.step() != SQLITE_ROW) return s.error("step");
  return static_cast<std::uint64_t>(s.col_int(0));
}

Result<int> Store::prune_progress_events(double finished_before_s) {
  if (auto ok = writable(); !ok) return std::unexpected(ok.error());
  Stmt s(db_,
         "DELETE FROM events WHERE json_extract(event,'$.type')='progress' AND session IN (SELECT id FROM sessions "
         "WHERE state IN ('done','aborted','failed') AND created_s + COALESCE(wall_s,0) < ?1)");
  s.real(1, finished_before_s);
  if (auto ok = s.run(); !ok) return std::unexpected(ok.error());
  return sqlite3_changes(db_);
}

}  // namespace calib::store
