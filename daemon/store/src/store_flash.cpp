// SPDX-License-Identifier: MIT
// The flash audit trail of the store: the two-step record of a flash write (begun, then
// completed), its reading, and the restores pending for lost devices (see store.hpp).
#include <sqlite3.h>

#include "calib/store/store.hpp"
#include "sqlite_stmt.hpp"

namespace calib::store {
namespace {

using detail::Stmt;

std::string pending_key(const std::string& session, const std::string& serial) {
  return session + '\n' + serial;
}

Result<void> insert_flash_write(sqlite3* db, const FlashWriteRow& w) {
  Stmt s(db,
         "INSERT INTO flash_writes(session,serial,uid,time_s,old_generation,new_generation,error) "
         "VALUES(?1,?2,?3,?4,?5,?6,?7)");
  if (w.session.empty()) {
    s.null(1);
  } else {
    s.text(1, w.session);
  }
  s.text(2, w.serial).integer(3, w.uid).real(4, w.time_s).opt_integer(5, w.old_generation);
  s.opt_integer(6, w.new_generation).text(7, w.error);
  return s.run();
}

// The JSON in column 0 of the statement's one row; none when there is no row.
Result<std::optional<nlohmann::json>> optional_json_column(Stmt& s, const char* what) {
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<nlohmann::json>{};
  if (rc != SQLITE_ROW) return s.error(what);
  auto j = detail::parse_json(s.col_text(0));
  if (!j) return std::unexpected(j.error());
  return std::optional<nlohmann::json>(std::move(*j));
}

}  // namespace

Result<void> Store::begin_flash_write(const std::string& session, const std::string& serial, std::uint32_t uid,
                                      double time_s) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "INSERT INTO flash_writes(session,serial,uid,time_s,error) VALUES(?1,?2,?3,?4,?5)");
  if (session.empty()) {
    s.null(1);
  } else {
    s.text(1, session);
  }
  s.text(2, serial).integer(3, uid).real(4, time_s).text(5, kFlashWriteInProgress);
  if (auto ok = s.run(); !ok) return ok;
  pending_flash_[pending_key(session, serial)] = sqlite3_last_insert_rowid(db_);
  return {};
}

Result<void> Store::add_flash_write(const FlashWriteRow& w) {
  auto recorded = [&]() -> Result<void> {
    if (auto ok = writable(); !ok) return ok;
    const auto pending = pending_flash_.find(pending_key(w.session, w.serial));
    if (pending != pending_flash_.end()) {
      Stmt u(db_, "UPDATE flash_writes SET uid=?2,time_s=?3,old_generation=?4,new_generation=?5,error=?6 WHERE id=?1");
      u.integer(1, pending->second).integer(2, w.uid).real(3, w.time_s).opt_integer(4, w.old_generation);
      u.opt_integer(5, w.new_generation).text(6, w.error);
      if (auto ok = u.run(); !ok) return ok;
      pending_flash_.erase(pending);
      return {};
    }
    return insert_flash_write(db_, w);
  }();
  if (!recorded && !halt_) {
    halt_ = "a flash write on device " + w.serial + (w.session.empty() ? "" : " (session " + w.session + ")") +
            " could not be recorded (" + recorded.error().message + "); the device's active record is not in the store";
  }
  return recorded;
}

Result<int> Store::settle_interrupted_flash_writes() {
  if (auto ok = writable(); !ok) return std::unexpected(ok.error());
  Stmt s(db_, "UPDATE flash_writes SET error=?2 WHERE error=?1");
  s.text(1, kFlashWriteInProgress)
      .text(2,
            "interrupted: the daemon stopped during this write; its outcome was not recorded "
            "(calibctl device-info shows the device's active record)");
  if (auto ok = s.run(); !ok) return std::unexpected(ok.error());
  return sqlite3_changes(db_);
}

Result<std::vector<FlashWriteRow>> Store::flash_writes(const std::string& serial) {
  Stmt s(db_,
         "SELECT session,serial,uid,time_s,old_generation,new_generation,error FROM flash_writes "
         "WHERE serial=?1 ORDER BY id");
  if (!s.ok()) return s.error("prepare");
  s.text(1, serial);
  std::vector<FlashWriteRow> out;
  while (s.step() == SQLITE_ROW) {
    FlashWriteRow w;
    w.session = s.col_text(0);
    w.serial = s.col_text(1);
    w.uid = static_cast<std::uint32_t>(s.col_int(2));
    w.time_s = s.col_real(3);
    if (!s.col_null(4)) w.old_generation = static_cast<std::uint32_t>(s.col_int(4));
    if (!s.col_null(5)) w.new_generation = static_cast<std::uint32_t>(s.col_int(5));
    w.error = s.col_text(6);
    out.push_back(std::move(w));
  }
  return out;
}

Result<void> Store::put_pending_restore(const PendingRestoreRow& row) {
  auto stored = [&]() -> Result<void> {
    if (auto ok = writable(); !ok) return ok;
    Stmt s(db_,
           "INSERT OR REPLACE INTO pending_restores(serial,session,uid,since_s,unverified_generation,"
           "previous_generation,text) VALUES(?1,?2,?3,?4,?5,?6,?7)");
    s.text(1, row.serial);
    if (row.session.empty()) {
      s.null(2);
    } else {
      s.text(2, row.session);
    }
    s.integer(3, row.uid).real(4, row.time_s).integer(5, row.unverified_generation);
    s.opt_integer(6, row.previous_generation).text(7, row.text);
    return s.run();
  }();
  if (!stored && !halt_) {
    halt_ = "device " + row.serial + " was lost with " + row.text + ", and the store could not record it (" +
            stored.error().message + ")";
  }
  return stored;
}

Result<std::optional<PendingRestoreRow>> Store::pending_restore(const std::string& serial) {
  Stmt s(db_,
         "SELECT session,uid,since_s,unverified_generation,previous_generation,text FROM pending_restores "
         "WHERE serial=?1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, serial);
  const int rc = s.step();
  if (rc == SQLITE_DONE) return std::optional<PendingRestoreRow>{};
  if (rc != SQLITE_ROW) return s.error("select pending restore");
  PendingRestoreRow row;
  row.serial = serial;
  row.session = s.col_text(0);
  row.uid = static_cast<std::uint32_t>(s.col_int(1));
  row.time_s = s.col_real(2);
  row.unverified_generation = static_cast<std::uint32_t>(s.col_int(3));
  if (!s.col_null(4)) row.previous_generation = static_cast<std::uint32_t>(s.col_int(4));
  row.text = s.col_text(5);
  return std::optional<PendingRestoreRow>(std::move(row));
}

Result<void> Store::clear_pending_restore(const std::string& serial) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "DELETE FROM pending_restores WHERE serial=?1");
  s.text(1, serial);
  return s.run();
}

Result<void> Store::put_host_calibration(const std::string& serial, const nlohmann::json& record) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "INSERT OR REPLACE INTO host_calibrations(serial,record) VALUES(?1,?2)");
  s.text(1, serial).text(2, record.dump());
  return s.run();
}

Result<void> Store::archive_calibration(const std::string& session, const std::string& serial, double time_s,
                                        const nlohmann::json& record) {
  if (auto ok = writable(); !ok) return ok;
  Stmt s(db_, "INSERT INTO calibration_archive(session,serial,time_s,record) VALUES(?1,?2,?3,?4)");
  if (session.empty()) {
    s.null(1);
  } else {
    s.text(1, session);
  }
  s.text(2, serial).real(3, time_s).text(4, record.dump());
  return s.run();
}

Result<std::optional<nlohmann::json>> Store::latest_archived_calibration(const std::string& serial) {
  Stmt s(db_, "SELECT record FROM calibration_archive WHERE serial=?1 ORDER BY id DESC LIMIT 1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, serial);
  return optional_json_column(s, "select archived calibration");
}

Result<std::optional<nlohmann::json>> Store::host_calibration(const std::string& serial) {
  Stmt s(db_, "SELECT record FROM host_calibrations WHERE serial=?1");
  if (!s.ok()) return s.error("prepare");
  s.text(1, serial);
  return optional_json_column(s, "select host calibration");
}

}  // namespace calib::store
