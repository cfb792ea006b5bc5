// SPDX-License-Identifier: MIT
// One daemon per database: the state directory and the exclusive lock that calibd takes
// before it reads or writes anything.
//
// Problem: two daemons on one database restore the same live session and open the same
// device (sequence gaps, failed writes, a record written twice). The lock is flock(2) on
// "<db>.lock" beside the database (LOCK_EX | LOCK_NB, held for the process's lifetime; the
// kernel drops it when the process dies, so kill -9 leaves no stale lock). The holder writes
// its pid into the file so the refusal can name it. The directory is created 0750 and the
// lock file 0640, so only the daemon's user and group see the state.
#pragma once

#include <string>

#include "calib/result.hpp"

namespace calib::store {

// Creates the database's parent directories that do not exist (mode 0750).
Result<void> prepare_directory(const std::string& db_path);

class StoreLock {
 public:
  // The lock of `db_path`; ErrorCode::kBusy (with the holder's pid) when another process
  // holds it.
  static Result<StoreLock> acquire(const std::string& db_path);
  StoreLock(StoreLock&& other) noexcept : fd_(other.fd_) { other.fd_ = -1; }
  StoreLock& operator=(StoreLock&&) = delete;
  StoreLock(const StoreLock&) = delete;
  StoreLock& operator=(const StoreLock&) = delete;
  ~StoreLock();

 private:
  explicit StoreLock(int fd) : fd_(fd) {}
  int fd_;
};

}  // namespace calib::store
