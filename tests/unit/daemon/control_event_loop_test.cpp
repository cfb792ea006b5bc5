// SPDX-License-Identifier: MIT
// Unit tests of calib::runtime::EventLoop: fd readiness, self-removal inside a callback,
// timers (one-shot, repeating, cancel), cross-thread post ordering, signals, and that a
// throwing callback does not stop the loop.
#include <gtest/gtest.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <thread>
#include <vector>

#include "calib/runtime/event_loop.hpp"

namespace calib::runtime {
namespace {

using namespace std::chrono_literals;

TEST(EventLoop, FdCallbackSeesReadinessAndMayRemoveItself) {
  EventLoop loop;
  ASSERT_TRUE(loop.valid());
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  int calls = 0;
  ASSERT_TRUE(loop.add_fd(fds[0], EPOLLIN, [&](std::uint32_t ev) {
    ++calls;
    EXPECT_TRUE(ev & EPOLLIN);
    char c;
    ASSERT_EQ(::read(fds[0], &c, 1), 1);
    loop.remove_fd(fds[0]);
    loop.stop();
  }));
  EXPECT_FALSE(loop.add_fd(fds[0], EPOLLIN, [](std::uint32_t) {})) << "duplicate add must fail";
  ASSERT_EQ(::write(fds[1], "x", 1), 1);
  ASSERT_EQ(::write(fds[1], "y", 1), 1);  // still readable, but removed: no second call
  ASSERT_TRUE(loop.run());
  EXPECT_EQ(calls, 1);
  EXPECT_FALSE(loop.modify_fd(fds[0], EPOLLIN)) << "modify of a removed fd must fail";
  ::close(fds[0]);
  ::close(fds[1]);
}

TEST(EventLoop, OneShotAndRepeatingTimersAndCancel) {
  EventLoop loop;
  int ticks = 0;
  int one_shot = 0;
  bool cancelled_fired = false;
  auto cancelled = loop.add_timer(5ms, [&] { cancelled_fired = true; });
  ASSERT_TRUE(cancelled);
  loop.cancel_timer(*cancelled);
  ASSERT_TRUE(loop.add_timer(1ms, [&] { ++one_shot; }));
  TimerId rep = 0;
  auto r = loop.add_timer(
      2ms,
      [&] {
        if (++ticks == 5) {
          loop.cancel_timer(rep);  // cancelling itself from inside its callback
          (void)loop.add_timer(20ms, [&] { loop.stop(); });
        }
      },
      /*repeat=*/true);
  ASSERT_TRUE(r);
  rep = *r;
  const auto t0 = std::chrono::steady_clock::now();
  ASSERT_TRUE(loop.run());
  EXPECT_EQ(ticks, 5);
  EXPECT_EQ(one_shot, 1);
  EXPECT_FALSE(cancelled_fired);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, 30ms);
}

TEST(EventLoop, ZeroDelayTimerStillFires) {
  EventLoop loop;
  bool fired = false;
  ASSERT_TRUE(loop.add_timer(0ms, [&] {
    fired = true;
    loop.stop();
  }));
  ASSERT_TRUE(loop.run());
  EXPECT_TRUE(fired);
}

TEST(EventLoop, PostFromManyThreadsRunsEverythingOnTheLoopThreadInPerThreadOrder) {
  EventLoop loop;
  constexpr int kThreads = 4;
  constexpr int kPerThread = 2000;
  std::vector<std::vector<int>> seen(kThreads);
  std::atomic<int> total{0};
  std::thread::id loop_id;
  std::thread runner([&] {
    loop_id = std::this_thread::get_id();
    ASSERT_TRUE(loop.run());
  });
  std::vector<std::thread> posters;
  bool all_on_loop = true;
  for (int t = 0; t < kThreads; ++t) {
    posters.emplace_back([&, t] {
      for (int i = 0; i < kPerThread; ++i) {
        loop.post([&, t, i] {
          all_on_loop = all_on_loop && loop.in_loop_thread();
          seen[static_cast<std::size_t>(t)].push_back(i);
          if (++total == kThreads * kPerThread) loop.stop();
        });
      }
    });
  }
  for (auto& p : posters) p.join();
  runner.join();
  EXPECT_TRUE(all_on_loop);
  for (const auto& v : seen) {
    ASSERT_EQ(v.size(), static_cast<std::size_t>(kPerThread));
    for (int i = 0; i < kPerThread; ++i) ASSERT_EQ(v[static_cast<std::size_t>(i)], i);
  }
  EXPECT_FALSE(loop.in_loop_thread());
}

TEST(EventLoop, ThrowingCallbackIsContainedAndLoopContinues) {
  EventLoop loop;
  bool after = false;
  loop.post([] { throw std::runtime_error("boom"); });
  loop.post([&] {
    after = true;
    loop.stop();
  });
  ASSERT_TRUE(loop.run());
  EXPECT_TRUE(after);
}

TEST(EventLoop, StopBeforeRunReturnsAtOnceAndLoopIsReusable) {
  EventLoop loop;
  loop.stop();
  ASSERT_TRUE(loop.run());
  int n = 0;
  loop.post([&] {
    ++n;
    loop.stop();
  });
  ASSERT_TRUE(loop.run());
  EXPECT_EQ(n, 1);
}

TEST(EventLoop, SignalsArriveThroughSignalfd) {
  EventLoop loop;
  int got = 0;
  ASSERT_TRUE(loop.watch_signals({SIGUSR1}, [&](int signo) {
    got = signo;
    loop.stop();
  }));
  std::thread killer([] {
    std::this_thread::sleep_for(10ms);
    ::kill(::getpid(), SIGUSR1);
  });
  ASSERT_TRUE(loop.run());
  killer.join();
  EXPECT_EQ(got, SIGUSR1);
}

TEST(EventLoop, PendingEventOfAFdRemovedEarlierInTheBatchIsDropped) {
  EventLoop loop;
  const int a = ::eventfd(1, EFD_NONBLOCK);
  const int b = ::eventfd(1, EFD_NONBLOCK);
  int b_calls = 0;
  int a_calls = 0;
  // Whichever of a/b runs first removes the other; the other must not run.
  std::uint64_t v = 0;
  ASSERT_TRUE(loop.add_fd(a, EPOLLIN, [&](std::uint32_t) {
    ++a_calls;
    (void)::read(a, &v, sizeof v);
    loop.remove_fd(b);
  }));
  ASSERT_TRUE(loop.add_fd(b, EPOLLIN, [&](std::uint32_t) {
    ++b_calls;
    (void)::read(b, &v, sizeof v);
    loop.remove_fd(a);
  }));
  ASSERT_TRUE(loop.add_timer(20ms, [&] { loop.stop(); }));
  ASSERT_TRUE(loop.run());
  EXPECT_EQ(a_calls + b_calls, 1) << "a removed fd's pending event was delivered";
  ::close(a);
  ::close(b);
}

}  // namespace
}  // namespace calib::runtime
