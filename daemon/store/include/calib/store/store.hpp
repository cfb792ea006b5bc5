// SPDX-License-Identifier: MIT
// The daemon's persistent store: SQLite in WAL mode, one connection owned by the event-loop
// thread.
//
// Problem: a session must survive a daemon crash (kill -9) and a device unplug, and every
// flash write must leave an audit trail. Every state change is written before it is
// announced (one short transaction per change; synchronous=NORMAL in WAL keeps commits
// durable across a process crash). A store that fails to open is an error value; a failed
// write is logged by the caller and never takes the daemon down.
//
// Schema (version 1): devices, sessions, session_devices, pose_status, pose_windows, results,
// flash_writes (audit: uid, time, old/new generation, error), events. See docs/daemon.md.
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

struct FlashWriteRow {
  std::string session;  // empty for a direct WriteCalibration
  std::string serial;
  std::uint32_t uid = 0;
  double time_s = 0.0;
  std::optional<std::uint32_t> old_generation;
  std::optional<std::uint32_t> new_generation;
  std::string error;
};

class Store {
 public:
  // Opens (creating if needed) the database; ":memory:" works for tests.
  static Result<std::unique_ptr<Store>> open(const std::string& path);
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
  Result<void> delete_pose_windows(const std::string& session, int pose);
  // serial → pose → window
  Result<std::map<std::string, std::map<int, solver::PoseWindow>>> pose_windows(const std::string& session);

  // The outcome of one device (io.calibd DeviceOutcome JSON).
  Result<void> put_result(const std::string& session, const std::string& serial, const nlohmann::json& outcome);
  Result<std::vector<nlohmann::json>> results(const std::string& session);

  Result<void> add_flash_write(const FlashWriteRow& w);
  Result<std::vector<FlashWriteRow>> flash_writes(const std::string& serial);

  Result<void> add_event(const std::string& session, std::uint64_t seq, const nlohmann::json& event);
  Result<std::vector<nlohmann::json>> events(const std::string& session, std::uint64_t after_seq);
  Result<std::uint64_t> last_event_seq(const std::string& session);

 private:
  explicit Store(sqlite3* db) : db_(db) {}
  Result<void> exec(const char* sql);
  sqlite3* db_;
};

}  // namespace calib::store
