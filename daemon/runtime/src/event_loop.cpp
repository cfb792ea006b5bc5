// SPDX-License-Identifier: MIT
// The daemon's event loop: one epoll instance multiplexing client sockets, timers
// (timerfd), cross-thread posts (eventfd) and SIGTERM/SIGINT (signalfd).
//
// Failures it survives: EINTR from epoll_wait; callbacks that remove their own (or any
// other) fd or timer while events for them are still in the current batch; callbacks
// that throw (logged, the loop keeps running); post() from any thread at any time.
#include "calib/runtime/event_loop.hpp"

#include <sys/eventfd.h>
#include <sys/signalfd.h>
#include <sys/timerfd.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <exception>
#include <string>

#include "calib/errno_text.hpp"

namespace calib::runtime {
namespace {

constexpr int kMaxEventsPerWait = 64;

// epoll user data: fd in the low 32 bits, registration generation in the high 32 bits.
std::uint64_t pack(int fd, std::uint32_t generation) {
  return (static_cast<std::uint64_t>(generation) << 32) | static_cast<std::uint32_t>(fd);
}

std::string errno_text(const char* what) {
  return std::string(what) + ": " + calib::errno_message(errno);
}

template <typename Fn>
void run_guarded(const char* what, Fn&& fn) {
  try {
    fn();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibd: event loop: %s callback threw: %s\n", what, e.what());
  } catch (...) {
    std::fprintf(stderr, "calibd: event loop: %s callback threw a non-exception\n", what);
  }
}

}  // namespace

EventLoop::EventLoop() {
  epoll_fd_ = ::epoll_create1(EPOLL_CLOEXEC);
  if (epoll_fd_ < 0) {
    init_error_ = Error{ErrorCode::kIo, errno_text("epoll_create1")};
    return;
  }
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) {
    init_error_ = Error{ErrorCode::kIo, errno_text("eventfd")};
    return;
  }
  epoll_event ev{};
  ev.events = EPOLLIN;
  ev.data.u64 = pack(wake_fd_, 0);
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, wake_fd_, &ev) != 0) {
    init_error_ = Error{ErrorCode::kIo, errno_text("epoll_ctl(eventfd)")};
    ::close(wake_fd_);
    wake_fd_ = -1;
  }
}

EventLoop::~EventLoop() {
  for (auto& [id, timer] : timers_) ::close(timer.fd);
  if (signal_fd_ >= 0) ::close(signal_fd_);
  if (wake_fd_ >= 0) ::close(wake_fd_);
  if (epoll_fd_ >= 0) ::close(epoll_fd_);
}

Result<void> EventLoop::add_fd(int fd, std::uint32_t events, FdCallback callback) {
  if (!valid()) return std::unexpected(init_error_);
  if (fd < 0 || !callback) return fail(ErrorCode::kInvalidArgument, "add_fd: bad fd or callback");
  if (watches_.contains(fd)) return fail(ErrorCode::kBusy, "add_fd: fd already watched");
  const std::uint32_t generation = next_generation_++;
  epoll_event ev{};
  ev.events = events;
  ev.data.u64 = pack(fd, generation);
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_ADD, fd, &ev) != 0) {
    return fail(ErrorCode::kIo, errno_text("epoll_ctl(ADD)"));
  }
  watches_[fd] = std::make_shared<Watch>(Watch{std::move(callback), generation});
  return {};
}

Result<void> EventLoop::modify_fd(int fd, std::uint32_t events) {
  auto it = watches_.find(fd);
  if (it == watches_.end()) return fail(ErrorCode::kNotFound, "modify_fd: fd not watched");
  epoll_event ev{};
  ev.events = events;
  ev.data.u64 = pack(fd, it->second->generation);
  if (::epoll_ctl(epoll_fd_, EPOLL_CTL_MOD, fd, &ev) != 0) {
    return fail(ErrorCode::kIo, errno_text("epoll_ctl(MOD)"));
  }
  return {};
}

void EventLoop::remove_fd(int fd) {
  auto it = watches_.find(fd);
  if (it == watches_.end()) return;
  ::epoll_ctl(epoll_fd_, EPOLL_CTL_DEL, fd, nullptr);
  watches_.erase(it);
}

Result<TimerId> EventLoop::add_timer(std::chrono::milliseconds delay, TimerCallback callback, bool repeat) {
  if (!valid()) return std::unexpected(init_error_);
  if (!callback) return fail(ErrorCode::kInvalidArgument, "add_timer: empty callback");
  int tfd = ::timerfd_create(CLOCK_MONOTONIC, TFD_CLOEXEC | TFD_NONBLOCK);
  if (tfd < 0) return fail(ErrorCode::kIo, errno_text("timerfd_create"));
  // A zero delay would disarm the timer: fire after 1 ns instead.
  const auto ns = std::max<std::int64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(delay).count(), 1);
  itimerspec spec{};
  spec.it_value.tv_sec = static_cast<time_t>(ns / 1'000'000'000);
  spec.it_value.tv_nsec = static_cast<long>(ns % 1'000'000'000);
  if (repeat) spec.it_interval = spec.it_value;
  if (::timerfd_settime(tfd, 0, &spec, nullptr) != 0) {
    ::close(tfd);
    return fail(ErrorCode::kIo, errno_text("timerfd_settime"));
  }
  const TimerId id = next_timer_id_++;
  auto added = add_fd(tfd, EPOLLIN, [this, id](std::uint32_t) { on_timer(id); });
  if (!added) {
    ::close(tfd);
    return std::unexpected(added.error());
  }
  timers_[id] = Timer{tfd, std::move(callback), repeat};
  return id;
}

void EventLoop::cancel_timer(TimerId id) {
  auto it = timers_.find(id);
  if (it == timers_.end()) return;
  remove_fd(it->second.fd);
  ::close(it->second.fd);
  timers_.erase(it);
}

void EventLoop::on_timer(TimerId id) {
  auto it = timers_.find(id);
  if (it == timers_.end()) return;
  std::uint64_t expirations = 0;
  if (::read(it->second.fd, &expirations, sizeof expirations) != sizeof expirations) return;
  // Copy: the callback may cancel this timer (destroying the stored function).
  TimerCallback callback = it->second.callback;
  if (!it->second.repeat) cancel_timer(id);
  run_guarded("timer", callback);
}

Result<void> EventLoop::watch_signals(std::initializer_list<int> signals, SignalCallback callback) {
  if (!valid()) return std::unexpected(init_error_);
  sigset_t mask;
  sigemptyset(&mask);
  for (int s : signals) sigaddset(&mask, s);
  if (::pthread_sigmask(SIG_BLOCK, &mask, nullptr) != 0) {
    return fail(ErrorCode::kIo, "pthread_sigmask failed");
  }
  if (signal_fd_ >= 0) {
    remove_fd(signal_fd_);
    ::close(signal_fd_);
  }
  signal_fd_ = ::signalfd(-1, &mask, SFD_CLOEXEC | SFD_NONBLOCK);
  if (signal_fd_ < 0) return fail(ErrorCode::kIo, errno_text("signalfd"));
  signal_callback_ = std::move(callback);
  return add_fd(signal_fd_, EPOLLIN, [this](std::uint32_t) {
    signalfd_siginfo info{};
    while (::read(signal_fd_, &info, sizeof info) == sizeof info) {
      const int signo = static_cast<int>(info.ssi_signo);
      run_guarded("signal", [&] { signal_callback_(signo); });
    }
  });
}

void EventLoop::post(std::function<void()> fn) {
  {
    std::lock_guard lock(posted_mutex_);
    posted_.push_back(std::move(fn));
  }
  const std::uint64_t one = 1;
  // EAGAIN means the counter is already non-zero: the loop will wake anyway.
  [[maybe_unused]] auto n = ::write(wake_fd_, &one, sizeof one);
}

void EventLoop::drain_posted() {
  std::uint64_t counter = 0;
  [[maybe_unused]] auto n = ::read(wake_fd_, &counter, sizeof counter);
  std::vector<std::function<void()>> batch;
  {
    std::lock_guard lock(posted_mutex_);
    batch.swap(posted_);
  }
  for (auto& fn : batch) {
    if (fn) run_guarded("posted", fn);
  }
}

void EventLoop::stop() {
  stop_requested_.store(true);
  const std::uint64_t one = 1;
  [[maybe_unused]] auto n = ::write(wake_fd_, &one, sizeof one);
}

bool EventLoop::in_loop_thread() const noexcept {
  return running_.load() && loop_thread_.load() == std::this_thread::get_id();
}

Result<void> EventLoop::run() {
  if (!valid()) return std::unexpected(init_error_);
  if (running_.exchange(true)) return fail(ErrorCode::kState, "run: already running");
  loop_thread_.store(std::this_thread::get_id());
  std::array<epoll_event, kMaxEventsPerWait> events{};
  Result<void> outcome{};
  while (!stop_requested_.load()) {
    const int n = ::epoll_wait(epoll_fd_, events.data(), kMaxEventsPerWait, -1);
    if (n < 0) {
      if (errno == EINTR) continue;
      outcome = fail(ErrorCode::kIo, errno_text("epoll_wait"));
      break;
    }
    for (int i = 0; i < n; ++i) {
      const std::uint64_t key = events[static_cast<std::size_t>(i)].data.u64;
      const int fd = static_cast<int>(key & 0xFFFF'FFFFu);
      if (fd == wake_fd_) {
        drain_posted();
        continue;
      }
      // Skip fds removed earlier in this batch, and a re-used fd number whose event
      // belongs to the previous owner (different generation).
      auto it = watches_.find(fd);
      if (it == watches_.end() || it->second->generation != (key >> 32)) continue;
      // Hold the watch alive: the callback may remove itself.
      std::shared_ptr<Watch> watch = it->second;
      const std::uint32_t ev = events[static_cast<std::size_t>(i)].events;
      run_guarded("fd", [&] { watch->callback(ev); });
    }
  }
  stop_requested_.store(false);
  loop_thread_.store(std::thread::id{});
  running_.store(false);
  return outcome;
}

}  // namespace calib::runtime
