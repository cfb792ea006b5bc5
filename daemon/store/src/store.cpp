// SPDX-License-Identifier: MIT
// SQLite implementation of the daemon store (schema and guarantees in store.hpp).
#include "calib/store/store.hpp"

#include <fcntl.h>
#include <sqlite3.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>

#include "calib/errno_text.hpp"
#include "sqlite_stmt.hpp"

namespace calib::store {
namespace {

using detail::parse_json;
using detail::Stmt;

constexpr const char* kSchema = R"sql(
PRAGMA journal_mode=WAL;
PRAGMA synchronous=NORMAL;
PRAGMA foreign_keys=ON;
CREATE TABLE IF NOT EXISTS schema_version (version INTEGER NOT NULL);
INSERT INTO schema_version SELECT 1 WHERE NOT EXISTS (SELECT 1 FROM schema_version);
CREATE TABLE IF NOT EXISTS devices (
  serial TEXT PRIMARY KEY, id TEXT NOT NULL, family TEXT, vendor TEXT, model TEXT,
  firmware TEXT, transport TEXT, first_seen_s REAL, last_seen_s REAL);
CREATE TABLE IF NOT EXISTS sessions (
  id TEXT PRIMARY KEY, state TEXT NOT NULL, options TEXT NOT NULL,
  created_s REAL NOT NULL, wall_s REAL);
CREATE TABLE IF NOT EXISTS session_devices (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, slot INTEGER NOT NULL,
  serial TEXT NOT NULL, device_id TEXT NOT NULL, PRIMARY KEY (session, slot));
CREATE TABLE IF NOT EXISTS pose_status (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, pose INTEGER NOT NULL,
  status TEXT NOT NULL, PRIMARY KEY (session, pose));
CREATE TABLE IF NOT EXISTS pose_windows (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, serial TEXT NOT NULL,
  pose INTEGER NOT NULL, mean_x REAL, mean_y REAL, mean_z REAL, cov TEXT NOT NULL,
  n INTEGER NOT NULL, temp_c REAL, t_start_s REAL, t_end_s REAL, gravity TEXT,
  PRIMARY KEY (session, serial, pose));
CREATE TABLE IF NOT EXISTS pose_samples (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, serial TEXT NOT NULL,
  pose INTEGER NOT NULL, samples TEXT NOT NULL, PRIMARY KEY (session, serial, pose));
CREATE TABLE IF NOT EXISTS results (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, serial TEXT NOT NULL,
  outcome TEXT NOT NULL, PRIMARY KEY (session, serial));
CREATE TABLE IF NOT EXISTS flash_writes (
  id INTEGER PRIMARY KEY AUTOINCREMENT, session TEXT, serial TEXT NOT NULL, uid INTEGER NOT NULL,
  time_s REAL NOT NULL, old_generation INTEGER, new_generation INTEGER, error TEXT);
CREATE TABLE IF NOT EXISTS pending_restores (
  serial TEXT PRIMARY KEY, session TEXT, uid INTEGER NOT NULL, since_s REAL NOT NULL,
  unverified_generation INTEGER NOT NULL, previous_generation INTEGER, text TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS host_calibrations (
  serial TEXT PRIMARY KEY, record TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS calibration_archive (
  id INTEGER PRIMARY KEY AUTOINCREMENT, session TEXT, serial TEXT NOT NULL, time_s REAL NOT NULL,
  record TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS events (
  session TEXT NOT NULL REFERENCES sessions(id) ON DELETE CASCADE, seq INTEGER NOT NULL,
  event TEXT NOT NULL, PRIMARY KEY (session, seq));
)sql";

}  // namespace

Store::Store(sqlite3* db, std::string path, const StoreOptions& options)
    : db_(db), path_(std::move(path)), options_(options) {}

Result<std::unique_ptr<Store>> Store::open(const std::string& path, const StoreOptions& options) {
  const bool file = path != ":memory:" && !path.empty();
  if (file) {
    // Created 0640 before SQLite sees it (its -wal and -shm files take the database's mode);
    // an existing file with wider rights is narrowed.
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0640);
    if (fd < 0) return fail(ErrorCode::kIo, "open " + path + ": " + calib::errno_message(errno));
    struct stat st {};
    if (::fstat(fd, &st) == 0 && (st.st_mode & 07777) != 0640) (void)::fchmod(fd, 0640);
    ::close(fd);
    for (const char* suffix : {"-wal", "-shm"}) (void)::chmod((path + suffix).c_str(), 0640);
  }
  sqlite3* db = nullptr;
  const int rc =
      sqlite3_open_v2(path.c_str(), &db, SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE | SQLITE_OPEN_FULLMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    std::string msg = db ? sqlite3_errmsg(db) : "out of memory";
    sqlite3_close(db);
    return fail(ErrorCode::kIo, "open " + path + ": " + msg);
  }
  std::unique_ptr<Store> store(new Store(db, path, options));
  sqlite3_busy_handler(db, &Store::on_busy, store.get());
  if (file) {
    struct stat st {};
    if (::stat(path.c_str(), &st) != 0)
      return fail(ErrorCode::kIo, "stat " + path + ": " + calib::errno_message(errno));
    store->identity_ = {static_cast<std::uint64_t>(st.st_dev), static_cast<std::uint64_t>(st.st_ino)};
  }
  if (auto ok = store->check_integrity(); !ok) return std::unexpected(ok.error());
  if (auto ok = store->exec(kSchema); !ok) return std::unexpected(ok.error());
  return store;
}

int Store::on_busy(void* self, int attempt) {
  auto* store = static_cast<Store*>(self);
  const double now = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  if (attempt == 0) {
    store->busy_since_s_ = now;
    // Within a second of a write that timed out the lock is most likely still held: fail at
    // once, so stopping a session (a few writes) does not wait a timeout per write.
    if (now < store->busy_fail_fast_until_s_) return 0;
  }
  if (now - store->busy_since_s_ >= store->options_.busy_timeout_ms / 1000.0) {
    store->busy_fail_fast_until_s_ = now + 1.0;
    return 0;
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(2));
  return 1;
}

Result<void> Store::check_integrity() {
  const std::string refusal = "store " + path_ +
                              " is damaged; calibd refuses to use it (recovery: docs/operations.md, "
                              "\"Recovering a damaged database\"): ";
  Stmt s(db_, "PRAGMA integrity_check(8)");
  if (!s.ok()) return fail(ErrorCode::kCorrupt, refusal + sqlite3_errmsg(db_));
  std::string problems;
  int rc = SQLITE_ROW;
  while ((rc = s.step()) == SQLITE_ROW) {
    const std::string line = s.col_text(0);
    if (line != "ok") problems += (problems.empty() ? "" : "; ") + line;
  }
  if (rc != SQLITE_DONE) return fail(ErrorCode::kCorrupt, refusal + sqlite3_errmsg(db_));
  if (!problems.empty()) return fail(ErrorCode::kCorrupt, refusal + "integrity check: " + problems);
  return {};
}

Result<void> Store::check_file() {
  if (file_error_) return fail(ErrorCode::kIo, *file_error_);
  if (!identity_) return {};
  struct stat st {};
  std::string what;
  if (::stat(path_.c_str(), &st) != 0) {
    what = errno == ENOENT ? "was deleted" : std::string("cannot be checked: ") + calib::errno_message(errno);
  } else if (static_cast<std::uint64_t>(st.st_dev) != identity_->first ||
             static_cast<std::uint64_t>(st.st_ino) != identity_->second) {
    what = "was replaced by another file";
  }
  if (!what.empty()) {
    file_error_ = "the database file " + path_ + " " + what + " while calibd was running; nothing more can be stored";
    if (!halt_) halt_ = file_error_;
    return fail(ErrorCode::kIo, *file_error_);
  }
  return {};
}

Result<void> Store::writable() {
  return check_file();
}

Store::~Store() {
  sqlite3_close(db_);
}

Result<void> Store::exec(const char* sql) {
  char* err = nullptr;
  if (sqlite3_exec(db_, sql, nullptr, nullptr, &err) != SQLITE_OK) {
    std::string msg = err ? err : "unknown";
    sqlite3_free(err);
    return fail(ErrorCode::kIo, "sqlite: " + msg);
  }
  return {};
}

Result<void> Store::upsert_device(const DeviceRow& d, double now_s) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_,
         "INSERT INTO devices(serial,id,family,vendor,model,firmware,transport,first_seen_s,last_seen_s) "
         "VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?8) ON CONFLICT(serial) DO UPDATE SET id=?2,family=?3,vendor=?4,"
         "model=?5,firmware=?6,transport=?7,last_seen_s=?8");
  s.text(1, d.serial).text(2, d.id).text(3, d.family).text(4, d.vendor).text(5, d.model).text(6, d.firmware);
  s.text(7, d.transport).real(8, now_s);
  return s.run();
}

Result<std::vector<DeviceRow>> Store::devices() {
  Stmt s(db_, "SELECT serial,id,family,vendor,model,firmware,transport FROM devices ORDER BY serial");
  if (!s.ok()) return s.error("prepare");
  std::vector<DeviceRow> out;
  while (s.step() == SQLITE_ROW) {
    out.push_back(
        {s.col_text(0), s.col_text(1), s.col_text(2), s.col_text(3), s.col_text(4), s.col_text(5), s.col_text(6)});
  }
  return out;
}

Result<void> Store::create_session(const SessionRow& row) {
  if (auto ok = writable(); !ok) return ok;
  if (auto ok = exec("BEGIN"); !ok) return ok;
  auto body = [&]() -> Result<void> {
    Stmt s(db_, "INSERT INTO sessions(id,state,options,created_s,wall_s) VALUES(?1,?2,?3,?4,NULL)");
    s.text(1, row.id).text(2, row.state).text(3, row.options.dump()).real(4, row.created_s);
    if (auto ok = s.run(); !ok) return ok;
    for (std::size_t i = 0; i < row.serials.size(); ++i) {
      Stmt d(db_, "INSERT INTO session_devices(session,slot,serial,device_id) VALUES(?1,?2,?3,?4)");
      d.text(1, row.id).integer(2, static_cast<std::int64_t>(i)).text(3, row.serials[i]);
      d.text(4, i < row.ids.size() ? row.ids[i] : row.serials[i]);
      if (auto ok = d.run(); !ok) return ok;
    }
    return {};
  };
  auto result = body();
  (void)exec(result ? "COMMIT" : "ROLLBACK");
  return result;
}

Result<void> Store::set_session_state(const std::string& id, const std::string& state, std::optional<double> wall_s) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "UPDATE sessions SET state=?2, wall_s=?3 WHERE id=?1");
  s.text(1, id).text(2, state).opt_real(3, wall_s);
  return s.run();
}

namespace {
Result<std::vector<SessionRow>> read_sessions(sqlite3* db, Stmt& s) {
  if (!s.ok()) return s.error("prepare");
  std::vector<SessionRow> out;
  while (s.step() == SQLITE_ROW) {
    SessionRow r;
    r.id = s.col_text(0);
    r.state = s.col_text(1);
    auto opts = parse_json(s.col_text(2));
    if (!opts) return std::unexpected(opts.error());
    r.options = std::move(*opts);
    r.created_s = s.col_real(3);
    if (!s.col_null(4)) r.wall_s = s.col_real(4);
    out.push_back(std::move(r));
  }
  for (auto& r : out) {
    Stmt d(db, "SELECT serial,device_id FROM session_devices WHERE session=?1 ORDER BY slot");
    d.text(1, r.id);
    while (d.step() == SQLITE_ROW) {
      r.serials.push_back(d.col_text(0));
      r.ids.push_back(d.col_text(1));
    }
  }
  return out;
}
}  // namespace

Result<std::optional<SessionRow>> Store::session(const std::string& id) {
  Stmt s(db_, "SELECT id,state,options,created_s,wall_s FROM sessions WHERE id=?1");
  s.text(1, id);
  auto rows = read_sessions(db_, s);
  if (!rows) return std::unexpected(rows.error());
  if (rows->empty()) return std::optional<SessionRow>{};
  return std::optional<SessionRow>(std::move(rows->front()));
}

Result<std::vector<SessionRow>> Store::sessions(const std::string& state, int limit) {
  Stmt s(db_,
         "SELECT id,state,options,created_s,wall_s FROM sessions WHERE (?1 = '' OR state = ?1) "
         "ORDER BY created_s DESC, rowid DESC LIMIT ?2");
  s.text(1, state).integer(2, limit);
  return read_sessions(db_, s);
}

Result<std::vector<SessionRow>> Store::unfinished_sessions() {
  Stmt s(db_,
         "SELECT id,state,options,created_s,wall_s FROM sessions WHERE state NOT IN ('done','aborted','failed') "
         "ORDER BY created_s");
  return read_sessions(db_, s);
}

Result<void> Store::set_pose_status(const std::string& session, int pose, const std::string& status) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_,
         "INSERT INTO pose_status(session,pose,status) VALUES(?1,?2,?3) "
         "ON CONFLICT(session,pose) DO UPDATE SET status=?3");
  s.text(1, session).integer(2, pose).text(3, status);
  return s.run();
}

Result<std::map<int, std::string>> Store::pose_status(const std::string& session) {
  Stmt s(db_, "SELECT pose,status FROM pose_status WHERE session=?1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, session);
  std::map<int, std::string> out;
  while (s.step() == SQLITE_ROW) out[static_cast<int>(s.col_int(0))] = s.col_text(1);
  return out;
}

Result<void> Store::put_pose_window(const std::string& session, const std::string& serial, int pose,
                                    const solver::PoseWindow& w) {
  if (auto ok = writable(); !ok) return ok;
  nlohmann::json cov = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) cov.push_back(w.cov(i, j));
  }
  Stmt s(db_,
         "INSERT OR REPLACE INTO pose_windows(session,serial,pose,mean_x,mean_y,mean_z,cov,n,temp_c,t_start_s,"
         "t_end_s,gravity) VALUES(?1,?2,?3,?4,?5,?6,?7,?8,?9,?10,?11,?12)");
  s.text(1, session).text(2, serial).integer(3, pose).real(4, w.mean.x()).real(5, w.mean.y()).real(6, w.mean.z());
  s.text(7, cov.dump()).integer(8, w.n).real(9, w.temp_c).real(10, w.t_start_s).real(11, w.t_end_s);
  if (w.gravity_dir) {
    s.text(12, nlohmann::json::array({w.gravity_dir->x(), w.gravity_dir->y(), w.gravity_dir->z()}).dump());
  } else {
    s.null(12);
  }
  return s.run();
}

Result<void> Store::delete_pose_windows(const std::string& session, int pose) {
  if (auto ok = writable(); !ok) return ok;
  for (const char* sql : {"DELETE FROM pose_windows WHERE session=?1 AND pose=?2",
                          "DELETE FROM pose_samples WHERE session=?1 AND pose=?2"}) {
    Stmt s(db_, sql);
    s.text(1, session).integer(2, pose);
    if (auto ok = s.run(); !ok) return ok;
  }
  return {};
}

Result<void> Store::put_pose_samples(const std::string& session, const std::string& serial, int pose,
                                     const nlohmann::json& samples) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "INSERT OR REPLACE INTO pose_samples(session,serial,pose,samples) VALUES(?1,?2,?3,?4)");
  s.text(1, session).text(2, serial).integer(3, pose).text(4, samples.dump());
  return s.run();
}

Result<std::map<std::string, std::map<int, nlohmann::json>>> Store::pose_samples(const std::string& session) {
  Stmt s(db_, "SELECT serial,pose,samples FROM pose_samples WHERE session=?1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, session);
  std::map<std::string, std::map<int, nlohmann::json>> out;
  while (s.step() == SQLITE_ROW) {
    auto rows = parse_json(s.col_text(2));
    if (!rows || !rows->is_array()) return fail(ErrorCode::kCorrupt, "store: bad pose samples");
    out[s.col_text(0)][static_cast<int>(s.col_int(1))] = std::move(*rows);
  }
  return out;
}

Result<std::map<std::string, std::map<int, solver::PoseWindow>>> Store::pose_windows(const std::string& session) {
  Stmt s(db_,
         "SELECT serial,pose,mean_x,mean_y,mean_z,cov,n,temp_c,t_start_s,t_end_s,gravity FROM pose_windows "
         "WHERE session=?1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, session);
  std::map<std::string, std::map<int, solver::PoseWindow>> out;
  while (s.step() == SQLITE_ROW) {
    solver::PoseWindow w;
    w.mean = Eigen::Vector3d(s.col_real(2), s.col_real(3), s.col_real(4));
    auto cov = parse_json(s.col_text(5));
    if (!cov || !cov->is_array() || cov->size() != 9) return fail(ErrorCode::kCorrupt, "store: bad covariance");
    for (int i = 0; i < 9; ++i) w.cov(i / 3, i % 3) = (*cov)[static_cast<std::size_t>(i)].get<double>();
    w.n = static_cast<int>(s.col_int(6));
    w.temp_c = s.col_real(7);
    w.t_start_s = s.col_real(8);
    w.t_end_s = s.col_real(9);
    if (!s.col_null(10)) {
      auto g = parse_json(s.col_text(10));
      if (!g || !g->is_array() || g->size() != 3) return fail(ErrorCode::kCorrupt, "store: bad gravity");
      w.gravity_dir = Eigen::Vector3d((*g)[0].get<double>(), (*g)[1].get<double>(), (*g)[2].get<double>());
    }
    out[s.col_text(0)][static_cast<int>(s.col_int(1))] = w;
  }
  return out;
}

Result<void> Store::put_result(const std::string& session, const std::string& serial, const nlohmann::json& outcome) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "INSERT OR REPLACE INTO results(session,serial,outcome) VALUES(?1,?2,?3)");
  s.text(1, session).text(2, serial).text(3, outcome.dump());
  return s.run();
}

Result<std::vector<nlohmann::json>> Store::results(const std::string& session) {
  Stmt s(db_,
         "SELECT r.outcome FROM results r JOIN session_devices d ON d.session=r.session AND d.serial=r.serial "
         "WHERE r.session=?1 ORDER BY d.slot");
  if (!s.ok()) return s.error("prepare");
  s.text(1, session);
  std::vector<nlohmann::json> out;
  while (s.step() == SQLITE_ROW) {
    auto j = parse_json(s.col_text(0));
    if (!j) return std::unexpected(j.error());
    out.push_back(std::move(*j));
  }
  return out;
}

}  // namespace calib::store
