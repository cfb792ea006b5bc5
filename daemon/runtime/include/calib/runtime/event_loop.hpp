// SPDX-License-Identifier: MIT
// The daemon's single event-loop thread: epoll over file descriptors, timers (timerfd),
// cross-thread work (eventfd) and termination signals (signalfd).
//
// API note
//   EventLoop loop;                              // construct on any thread
//   loop.add_fd(fd, EPOLLIN, [](std::uint32_t events) { ... });   // loop thread only
//   loop.modify_fd(fd, EPOLLIN | EPOLLOUT);  loop.remove_fd(fd);   // loop thread only
//   TimerId t = loop.add_timer(std::chrono::milliseconds(100), cb, /*repeat=*/true);
//   loop.cancel_timer(t);                                          // loop thread only
//   loop.post([] { ... });        // ANY thread: runs the callable on the loop thread
//   loop.watch_signals({SIGTERM, SIGINT}, [](int signo) { ... });  // before run()
//   loop.run();                   // blocks until stop(); returns an error if epoll fails
//   loop.stop();                  // ANY thread (also from inside a callback)
// Callbacks run on the loop thread, one at a time. An exception escaping a callback is
// caught and logged to stderr by run(); it never unwinds out of the loop. A callback may
// add/remove any fd or timer, including its own.
#pragma once

#include <sys/epoll.h>

#include <atomic>
#include <chrono>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <memory>
#include <mutex>
#include <thread>
#include <unordered_map>
#include <vector>

#include "calib/result.hpp"

namespace calib::runtime {

using FdCallback = std::function<void(std::uint32_t epoll_events)>;
using TimerCallback = std::function<void()>;
using SignalCallback = std::function<void(int signo)>;
using TimerId = std::uint64_t;

class EventLoop {
 public:
  EventLoop();
  ~EventLoop();
  EventLoop(const EventLoop&) = delete;
  EventLoop& operator=(const EventLoop&) = delete;

  // False when construction could not create the epoll/eventfd (error() says why).
  bool valid() const noexcept { return epoll_fd_ >= 0 && wake_fd_ >= 0; }
  const Error& error() const noexcept { return init_error_; }

  Result<void> add_fd(int fd, std::uint32_t events, FdCallback callback);
  Result<void> modify_fd(int fd, std::uint32_t events);
  // Removing an unknown fd is not an error. Does not close the fd.
  void remove_fd(int fd);

  // One-shot or repeating timer; the first expiry is `delay` from now.
  Result<TimerId> add_timer(std::chrono::milliseconds delay, TimerCallback callback, bool repeat = false);
  void cancel_timer(TimerId id);

  // Blocks `signals` for the whole process (call before starting other threads) and
  // delivers them through a signalfd on the loop thread.
  Result<void> watch_signals(std::initializer_list<int> signals, SignalCallback callback);

  // Thread-safe: queue `fn` to run on the loop thread (in posting order).
  void post(std::function<void()> fn);

  Result<void> run();
  void stop();  // thread-safe; run() returns after the current callback
  bool running() const noexcept { return running_.load(); }
  // True when called from the thread currently inside run().
  bool in_loop_thread() const noexcept;

 private:
  struct Watch {
    FdCallback callback;
    std::uint32_t generation = 0;
  };
  struct Timer {
    int fd = -1;
    TimerCallback callback;
    bool repeat = false;
  };

  void drain_posted();
  void on_timer(TimerId id);

  int epoll_fd_ = -1;
  int wake_fd_ = -1;
  int signal_fd_ = -1;
  Error init_error_;
  std::unordered_map<int, std::shared_ptr<Watch>> watches_;
  std::unordered_map<TimerId, Timer> timers_;
  TimerId next_timer_id_ = 1;
  std::uint32_t next_generation_ = 1;
  SignalCallback signal_callback_;

  std::mutex posted_mutex_;
  std::vector<std::function<void()>> posted_;
  std::atomic<bool> running_{false};
  std::atomic<bool> stop_requested_{false};
  std::atomic<std::thread::id> loop_thread_{};
};

}  // namespace calib::runtime
