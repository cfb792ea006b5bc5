// SPDX-License-Identifier: MIT
// The daemon's worker thread: runs solver and blocking device jobs, posts continuations to
// the event loop. Catches everything a job throws.
#include <cstdio>
#include <exception>

#include "calib/runtime/event_loop.hpp"
#include "calib/runtime/executor.hpp"

namespace calib::runtime {

WorkerThread::WorkerThread(EventLoop& loop) : loop_(loop), thread_([this] { run(); }) {}

WorkerThread::~WorkerThread() {
  {
    std::lock_guard lock(mutex_);
    stopping_ = true;
    jobs_.clear();
  }
  cv_.notify_all();
  if (thread_.joinable()) thread_.join();
}

void WorkerThread::submit(WorkerJob job) {
  {
    std::lock_guard lock(mutex_);
    if (stopping_) return;
    jobs_.push_back(std::move(job));
  }
  cv_.notify_one();
}

void WorkerThread::run() {
  for (;;) {
    WorkerJob job;
    {
      std::unique_lock lock(mutex_);
      cv_.wait(lock, [this] { return stopping_ || !jobs_.empty(); });
      if (stopping_) return;
      job = std::move(jobs_.front());
      jobs_.pop_front();
    }
    try {
      Continuation next = job();
      if (next) loop_.post(std::move(next));
    } catch (const std::exception& e) {
      std::fprintf(stderr, "calibd: worker job failed: %s\n", e.what());
    } catch (...) {
      std::fprintf(stderr, "calibd: worker job failed with an unknown exception\n");
    }
  }
}

}  // namespace calib::runtime
