// SPDX-License-Identifier: MIT
// Work off the event loop: a job runs on a worker thread and returns a continuation that
// runs back on the event-loop thread. WorkerThread is the daemon's implementation (one
// thread, FIFO, so blocking device requests are serialised as Device requires);
// jobs never throw across the thread: an escaping exception becomes a logged error.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>

namespace calib::runtime {

class EventLoop;

using Continuation = std::function<void()>;
using WorkerJob = std::function<Continuation()>;

class Executor {
 public:
  virtual ~Executor() = default;
  virtual void submit(WorkerJob job) = 0;
};

class WorkerThread final : public Executor {
 public:
  explicit WorkerThread(EventLoop& loop);
  ~WorkerThread() override;  // finishes the running job, drops queued ones, joins
  WorkerThread(const WorkerThread&) = delete;
  WorkerThread& operator=(const WorkerThread&) = delete;

  void submit(WorkerJob job) override;

 private:
  void run();

  EventLoop& loop_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::deque<WorkerJob> jobs_;
  bool stopping_ = false;
  std::thread thread_;
};

}  // namespace calib::runtime
