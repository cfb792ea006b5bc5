// SPDX-License-Identifier: MIT
// Per-device request lanes: one FIFO worker thread per key (a device's serial), so the
// blocking requests of one device — a flash write step, a calibration read that waits for a
// silent device's timeouts — never delay another device's.
//
// Problem: a device that never answers makes every request to it take its full timeout
// (four attempts of 250 ms for a CAL_READ); on one shared worker, 20 such requests held up
// every other device and an admin's flash write by 20 s. Here a lane serialises the
// requests of its device (as drivers::Device and flash::CommitTarget require) and lanes
// run in parallel. submit_by() adds a deadline: a job still queued when it passes is not
// run, and its `expired` callback answers the caller at the deadline on the loop thread,
// so a caller waits at most the deadline plus the one request in flight.
//
// Threads: submit() and submit_by() from the event-loop thread (lane() anywhere it is
// given out); a lane's thread is created on first use and lives until the Lanes object is
// destroyed (one idle thread per device key seen in this run). Destruction finishes each
// lane's running job, drops queued ones (their continuations never run) and joins.
#pragma once

#include <chrono>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "calib/runtime/executor.hpp"

namespace calib::runtime {

class EventLoop;

class Lanes {
 public:
  explicit Lanes(EventLoop& loop);
  ~Lanes();
  Lanes(const Lanes&) = delete;
  Lanes& operator=(const Lanes&) = delete;

  // The executor of lane `key`, created on first use; the reference stays valid as long
  // as this object.
  Executor& lane(const std::string& key);
  // Runs `job` on lane `key` unless it has not started `deadline` from now; then `expired`
  // runs on the loop thread instead (exactly one of the job and `expired` runs).
  void submit_by(const std::string& key, std::chrono::milliseconds deadline, WorkerJob job,
                 const std::function<void()>& expired);

 private:
  EventLoop& loop_;
  std::map<std::string, std::unique_ptr<WorkerThread>> lanes_;
};

}  // namespace calib::runtime
