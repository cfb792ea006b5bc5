// SPDX-License-Identifier: MIT
// Unit tests of calib::runtime::Lanes: a blocked lane does not delay another, jobs of one
// lane run in order, and a job still queued at its deadline is not run while its caller is
// answered at the deadline (not when the lane frees).
#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <thread>
#include <vector>

#include "calib/runtime/event_loop.hpp"
#include "calib/runtime/lanes.hpp"

namespace calib::runtime {
namespace {

using namespace std::chrono_literals;
using SteadyClock = std::chrono::steady_clock;

double since(SteadyClock::time_point t0) {
  return std::chrono::duration<double>(SteadyClock::now() - t0).count();
}

TEST(Lanes, ABlockedLaneDoesNotDelayAnother) {
  EventLoop loop;
  ASSERT_TRUE(loop.valid());
  std::atomic<bool> release{false};  // before the lanes: their threads read it until they join
  Lanes lanes(loop);
  const auto t0 = SteadyClock::now();
  lanes.lane("silent").submit([&]() -> Continuation {
    while (!release) std::this_thread::sleep_for(1ms);  // a device that never answers
    return {};
  });
  double fast_s = -1.0;
  lanes.lane("fast").submit([&]() -> Continuation {
    return [&] {
      fast_s = since(t0);
      release = true;
      loop.stop();
    };
  });
  ASSERT_TRUE(loop.add_timer(5s, [&] {
    release = true;
    loop.stop();
  }));
  ASSERT_TRUE(loop.run());
  EXPECT_GE(fast_s, 0.0) << "the other lane's job never finished";
  EXPECT_LT(fast_s, 1.0);
}

TEST(Lanes, JobsOfOneLaneRunInOrder) {
  EventLoop loop;
  std::mutex m;  // before the lanes: their threads use them until they join
  std::vector<int> order;
  Lanes lanes(loop);
  for (int i = 0; i < 50; ++i) {
    lanes.lane("dev").submit([&, i]() -> Continuation {
      {
        std::lock_guard lock(m);
        order.push_back(i);
      }
      if (i == 49) return [&] { loop.stop(); };
      return {};
    });
  }
  ASSERT_TRUE(loop.add_timer(5s, [&] { loop.stop(); }));
  ASSERT_TRUE(loop.run());
  std::vector<int> expected(50);
  for (int i = 0; i < 50; ++i) expected[static_cast<std::size_t>(i)] = i;
  EXPECT_EQ(order, expected);
}

TEST(Lanes, AJobPastItsDeadlineIsNotRunAndItsCallerIsAnsweredAtTheDeadline) {
  EventLoop loop;
  std::atomic<bool> late_ran{false};  // before the lanes: their threads may touch it until they join
  double expired_s = -1.0;
  bool expired_on_loop = false;
  bool in_time_ran = false;
  bool in_time_expired = false;
  Lanes lanes(loop);
  const auto t0 = SteadyClock::now();
  lanes.lane("dev").submit([]() -> Continuation {
    std::this_thread::sleep_for(500ms);  // the request in flight
    return {};
  });
  lanes.submit_by(
      "dev", 100ms,
      [&]() -> Continuation {
        late_ran = true;
        return {};
      },
      [&] {
        expired_s = since(t0);
        expired_on_loop = loop.in_loop_thread();
      });
  lanes.submit_by(
      "dev", 3000ms,
      [&]() -> Continuation {
        return [&] {
          in_time_ran = true;
          loop.stop();
        };
      },
      [&] { in_time_expired = true; });
  ASSERT_TRUE(loop.add_timer(5s, [&] { loop.stop(); }));
  ASSERT_TRUE(loop.run());
  EXPECT_FALSE(late_ran) << "a job past its deadline never reaches the device";
  EXPECT_GE(expired_s, 0.09);
  EXPECT_LT(expired_s, 0.4) << "answered at the deadline, while the lane was still busy";
  EXPECT_TRUE(expired_on_loop);
  EXPECT_TRUE(in_time_ran);
  EXPECT_FALSE(in_time_expired);
}

}  // namespace
}  // namespace calib::runtime
