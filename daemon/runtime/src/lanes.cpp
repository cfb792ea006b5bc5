// SPDX-License-Identifier: MIT
// Per-device request lanes (see lanes.hpp).
#include "calib/runtime/lanes.hpp"

#include <atomic>
#include <cstdio>

#include "calib/runtime/event_loop.hpp"

namespace calib::runtime {
namespace {

// Who got the job first: the lane (started) or the deadline timer (expired).
enum JobState : int { kQueued = 0, kStarted = 1, kExpired = 2 };

}  // namespace

Lanes::Lanes(EventLoop& loop) : loop_(loop) {}

Lanes::~Lanes() = default;  // each WorkerThread finishes its running job and joins

Executor& Lanes::lane(const std::string& key) {
  auto& lane = lanes_[key];
  if (!lane) lane = std::make_unique<WorkerThread>(loop_);
  return *lane;
}

void Lanes::submit_by(const std::string& key, std::chrono::milliseconds deadline, WorkerJob job,
                      const std::function<void()>& expired) {
  auto state = std::make_shared<std::atomic<int>>(kQueued);
  lane(key).submit([state, job = std::move(job)]() -> Continuation {
    int queued = kQueued;
    if (!state->compare_exchange_strong(queued, kStarted)) return {};
    return job();
  });
  auto timer = loop_.add_timer(deadline, [state, expired] {
    int queued = kQueued;
    if (state->compare_exchange_strong(queued, kExpired)) expired();
  });
  if (!timer) {
    // Without a timer the job just runs when its turn comes; the caller still gets an answer.
    std::fprintf(stderr, "calibd: lane %s: no deadline timer: %s\n", key.c_str(), timer.error().message.c_str());
  }
}

}  // namespace calib::runtime
