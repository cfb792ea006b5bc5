// SPDX-License-Identifier: MIT
// The daemon's persistent store: SQLite in WAL mode, one connection owned by the event-loop
// thread.
//
// Problem: a session must survive a daemon crash (kill -9) and a device unplug, and every
// flash write must leave an audit trail. Every state change is written before it is
// announced (one short transaction per change; synchronous=NORMAL in WAL keeps commits
// durable across a process crash). The store never lies about what it holds:
//  - a store that fails to open, or a file that fails `PRAGMA integrity_check`, is an error
//    value (the daemon refuses to start; recovery in docs/operations.md);
//  - every write returns its failure (disk full, I/O error, a lock held by another process
//    for longer than the bounded busy timeout, 200 ms by default, and not at all for a
//    second after such a timeout, so a lock cannot stall the event loop for seconds); the
//    caller stops what depended on it (session: store_failed);
//  - before every write the path is checked to still name the open file (st_dev/st_ino):
//    a database deleted or replaced under the daemon fails every later write, and
//    halt_reason() tells the daemon to stop;
//  - a flash write is recorded in two steps: begin_flash_write() before the device is
//    touched (no row, no write) and add_flash_write() after; if that second write fails the
//    device holds a record the store does not, and halt_reason() says so. A row still "in
//    progress" at the next start (a daemon killed mid-write) is settled as interrupted.
//  - a device lost with an unverified record active has a pending_restores row (one per
//    serial) until the record is restored at its next attach, also after a restart; a
//    failure to write that row also sets halt_reason().
//  - progress events are coalesced: within StoreOptions::progress_interval_s a progress
//    event replaces the session's last row when that is a progress event, so at most one
//    progress row per session per interval is added (every other event is kept, and the
//    last stored seq is always the last sent); prune_progress_events() applies the
//    retention policy.
// The database file is created 0640 (its -wal/-shm inherit that mode); store_lock.hpp
// prepares its directory (0750) and the one-daemon-per-database lock.
//
//  - the host-side remainder of a device's latest calibration (what its family cannot store:
//    flash::HostCalibration as JSON) has one host_calibrations row per serial, replaced by
//    every newer one.
//  - before every flash write, the calibration the device applied (io.calibd Calibration
//    JSON and its location) has a calibration_archive row: the previous values of a device
//    that keeps no generations (x-IMU3, MAVLink) survive the write and the daemon.
// Schema (version 1): devices, sessions, session_devices, pose_status, pose_windows,
// pose_samples (added later; created in an older file on open), results, flash_writes (audit:
// uid, time, old/new generation, error), pending_restores, host_calibrations, events. See
// docs/daemon.md.
#pragma once

#include <cstdint>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/types.hpp"

struct sqlite3;

namespace calib::store {

struct DeviceRow {
  std::string serial;
  std::string id;
  std::string family;
  std::string vendor;
  std::string model;
  std::string firmware;
  std::string transport;
};

struct SessionRow {
  std::string id;
  std::string state;
  nlohmann::json options;            // session::encode_options
  std::vector<std::string> serials;  // in slot order
  std::vector<std::string> ids;
  double created_s = 0.0;
  std::optional<double> wall_s;
};

struct StoreOptions {
  int busy_timeout_ms = 200;         // how long a write waits for another process's lock
  double progress_interval_s = 0.0;  // progress coalescing interval; 0: store every progress event
};

// A flash write row that was begun and never completed (the outcome is unknown).
inline constexpr const char* kFlashWriteInProgress = "in progress: the outcome of this write is not recorded";

struct FlashWriteRow {
  std::string session;  // empty for a direct WriteCalibration
  std::string serial;
  std::uint32_t uid = 0;
  double time_s = 0.0;
  std::optional<std::uint32_t> old_generation;
  std::optional<std::uint32_t> new_generation;
  std::string error;
};

// A device that vanished with an unverified record active (flash::LostRecord): the
// generation believed active and the one its next attach must bring back.
struct PendingRestoreRow {
  std::string serial;
  std::string session;  // empty for a direct WriteCalibration
  std::uint32_t uid = 0;
  double time_s = 0.0;
  std::uint32_t unverified_generation = 0;
  std::optional<std::uint32_t> previous_generation;  // none: the empty state
  std::string text;                                  // "unverified generation N active, restore pending (...)"
};

class Store {
 public:
  // Opens (creating if needed, mode 0640) the database and checks its integrity; ":memory:"
  // works for tests. A damaged file is ErrorCode::kCorrupt.
  static Result<std::unique_ptr<Store>> open(const std::string& path, const StoreOptions& options = {});
  ~Store();
  Store(const Store&) = delete;
  Store& operator=(const Store&) = delete;

  Result<void> upsert_device(const DeviceRow& d, double now_s);
  Result<std::vector<DeviceRow>> devices();

  Result<void> create_session(const SessionRow& s);
  Result<void> set_session_state(const std::string& id, const std::string& state, std::optional<double> wall_s);
  Result<std::optional<SessionRow>> session(const std::string& id);
  // Newest first. Empty state: all.
  Result<std::vector<SessionRow>> sessions(const std::string& state, int limit);
  // Sessions whose state is not done / aborted / failed.
  Result<std::vector<SessionRow>> unfinished_sessions();

  Result<void> set_pose_status(const std::string& session, int pose, const std::string& status);
  Result<std::map<int, std::string>> pose_status(const std::string& session);
  Result<void> put_pose_window(const std::string& session, const std::string& serial, int pose,
                               const solver::PoseWindow& w);
  // Also deletes the pose's raw samples.
  Result<void> delete_pose_windows(const std::string& session, int pose);
  // serial → pose → window
  Result<std::map<std::string, std::map<int, solver::PoseWindow>>> pose_windows(const std::string& session);
  // The raw samples of a pose window: a JSON array of [t_us, x, y, z, temp_c or null] rows
  // (input units; at most session::kMaxRawSamplesPerPose, docs/operations.md "Raw samples").
  Result<void> put_pose_samples(const std::string& session, const std::string& serial, int pose,
                                const nlohmann::json& samples);
  // serial → pose → rows
  Result<std::map<std::string, std::map<int, nlohmann::json>>> pose_samples(const std::string& session);

  // The outcome of one device (io.calibd DeviceOutcome JSON).
  Result<void> put_result(const std::string& session, const std::string& serial, const nlohmann::json& outcome);
  Result<std::vector<nlohmann::json>> results(const std::string& session);

  // Before a device is written: a row marked kFlashWriteInProgress that the next
  // add_flash_write() for the same session and serial completes.
  Result<void> begin_flash_write(const std::string& session, const std::string& serial, std::uint32_t uid,
                                 double time_s);
  // Failing, it also sets halt_reason(): a write happened that the store does not hold.
  Result<void> add_flash_write(const FlashWriteRow& w);
  // Marks rows left in progress by an earlier run as interrupted; how many there were.
  Result<int> settle_interrupted_flash_writes();
  Result<std::vector<FlashWriteRow>> flash_writes(const std::string& serial);
  // Replaces the serial's row; failing, it also sets halt_reason() (the device applies a
  // record the store does not know must be restored).
  Result<void> put_pending_restore(const PendingRestoreRow& row);
  Result<std::optional<PendingRestoreRow>> pending_restore(const std::string& serial);
  Result<void> clear_pending_restore(const std::string& serial);

  // The serial's host-side calibration (io.calibd HostCalibration JSON), replacing the last.
  Result<void> put_host_calibration(const std::string& serial, const nlohmann::json& record);
  Result<std::optional<nlohmann::json>> host_calibration(const std::string& serial);
  // Before a write: the device's active calibration, {calibration, location} (session empty: a direct write).
  Result<void> archive_calibration(const std::string& session, const std::string& serial, double time_s,
                                   const nlohmann::json& record);
  // The newest archived record of the serial ({calibration, location}); none when never archived.
  Result<std::optional<nlohmann::json>> latest_archived_calibration(const std::string& serial);

  Result<void> add_event(const std::string& session, std::uint64_t seq, const nlohmann::json& event);
  Result<std::vector<nlohmann::json>> events(const std::string& session, std::uint64_t after_seq);
  Result<std::uint64_t> last_event_seq(const std::string& session);
  // Retention: deletes the progress events of sessions that finished (done, aborted,
  // failed) before `finished_before_s` (wall clock); how many rows went.
  Result<int> prune_progress_events(double finished_before_s);

  // The path still names the open database file (not deleted, not replaced); a failure is
  // sticky and sets halt_reason(). Every write checks it first.
  Result<void> check_file();
  // Why the daemon must not go on (database gone or replaced, a flash write not recorded).
  const std::optional<std::string>& halt_reason() const noexcept { return halt_; }

 private:
  Store(sqlite3* db, std::string path, const StoreOptions& options);
  Result<void> exec(const char* sql);
  Result<void> writable();
  Result<void> check_integrity();
  // SQLite busy handler: waits up to options_.busy_timeout_ms for another process's lock;
  // for a second after such a wait timed out, gives up at once.
  static int on_busy(void* self, int attempt);
  sqlite3* db_;
  std::string path_;
  StoreOptions options_;
  std::optional<std::pair<std::uint64_t, std::uint64_t>> identity_;  // st_dev, st_ino
  double busy_since_s_ = 0.0;                                        // steady clock
  double busy_fail_fast_until_s_ = 0.0;                              // steady clock
  std::optional<std::string> file_error_;                            // sticky: the path no longer names the open file
  std::optional<std::string> halt_;
  std::map<std::string, std::int64_t> pending_flash_;  // session + '\n' + serial → row id
  struct Coalescing {
    std::uint64_t seq = 0;  // the session's last row, a progress event
    double since_s = 0.0;   // steady clock: when that row was inserted
  };
  std::map<std::string, Coalescing> coalescing_;  // session → its open progress row
};

}  // namespace calib::store
