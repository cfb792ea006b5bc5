// SPDX-License-Identifier: MIT
// SpscRing and SeqTracker: capacity, overrun counting, wrap-around, and a 2-thread stress
// test that checks order and completeness (run it under CALIB_SANITIZE=thread for TSan).
#include <gtest/gtest.h>

#include <array>
#include <thread>
#include <vector>

#include "calib/drivers/seq_tracker.hpp"
#include "calib/drivers/spsc_ring.hpp"

namespace calib::drivers {
namespace {

TEST(SpscRing, CapacityRoundsUpToPowerOfTwo) {
  EXPECT_EQ(SpscRing<int>(0).capacity(), 2U);
  EXPECT_EQ(SpscRing<int>(5).capacity(), 8U);
  EXPECT_EQ(SpscRing<int>(1024).capacity(), 1024U);
}

TEST(SpscRing, FullRingRefusesAndCountsOverruns) {
  SpscRing<int> ring(4);
  for (int i = 0; i < 4; ++i) EXPECT_TRUE(ring.try_push(i));
  EXPECT_FALSE(ring.try_push(99));
  EXPECT_FALSE(ring.try_push(100));
  EXPECT_EQ(ring.overruns(), 2U);
  int v = -1;
  ASSERT_TRUE(ring.try_pop(v));
  EXPECT_EQ(v, 0);  // oldest data kept, never overwritten
  EXPECT_TRUE(ring.try_push(4));
  std::array<int, 8> out{};
  ASSERT_EQ(ring.pop_bulk(out), 4U);
  EXPECT_EQ(out[0], 1);
  EXPECT_EQ(out[3], 4);
  EXPECT_EQ(ring.size(), 0U);
  EXPECT_FALSE(ring.try_pop(v));
}

TEST(SpscRing, WrapsManyTimes) {
  SpscRing<std::uint32_t> ring(8);
  std::uint32_t next_in = 0;
  std::uint32_t next_out = 0;
  std::array<std::uint32_t, 3> out{};
  for (int round = 0; round < 10000; ++round) {
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(ring.try_push(next_in++));
    const std::size_t n = ring.pop_bulk(out);
    for (std::size_t i = 0; i < n; ++i) ASSERT_EQ(out[i], next_out++);
  }
  EXPECT_EQ(ring.overruns(), 0U);
}

TEST(SpscRing, TwoThreadStressKeepsOrderAndCountsEveryRefusal) {
  struct Item {
    std::uint64_t seq;
    std::uint64_t check;
  };
  constexpr std::uint64_t kItems = 2'000'000;
  SpscRing<Item> ring(1024);
  std::uint64_t refused = 0;
  std::thread producer([&] {
    for (std::uint64_t i = 0; i < kItems; ++i) {
      while (!ring.try_push(Item{i, ~i})) {
        ++refused;
        std::this_thread::yield();
      }
    }
  });
  std::uint64_t expected = 0;
  bool order_ok = true;
  std::array<Item, 64> out{};
  while (expected < kItems) {
    const std::size_t n = ring.pop_bulk(out);
    for (std::size_t i = 0; i < n; ++i) {
      order_ok = order_ok && out[i].seq == expected && out[i].check == ~expected;
      ++expected;
    }
    if (n == 0) std::this_thread::yield();
  }
  producer.join();
  EXPECT_TRUE(order_ok);
  EXPECT_EQ(expected, kItems);
  EXPECT_EQ(ring.overruns(), refused);
}

TEST(SeqTracker, CountsForwardGaps) {
  SeqTracker t;
  EXPECT_EQ(t.observe(10), 0U);
  EXPECT_EQ(t.observe(11), 0U);
  EXPECT_EQ(t.observe(15), 3U);
  EXPECT_EQ(t.observe(16), 0U);
  EXPECT_EQ(t.gaps(), 3U);
}

TEST(SeqTracker, WrapAtTwoToThe32IsContiguous) {
  SeqTracker t;
  t.observe(0xFFFFFFFEU);
  t.observe(0xFFFFFFFFU);
  t.observe(0);
  t.observe(2);
  EXPECT_EQ(t.gaps(), 1U);
}

TEST(SeqTracker, BackwardJumpIsResyncAndRepeatIsDuplicate) {
  SeqTracker t;
  t.observe(1000);
  t.observe(1001);
  t.observe(1001);  // duplicate
  EXPECT_EQ(t.duplicates(), 1U);
  t.observe(5);  // device restarted its counter
  EXPECT_EQ(t.resyncs(), 1U);
  t.observe(6);
  EXPECT_EQ(t.gaps(), 0U);
  t.reset();
  t.observe(500);
  EXPECT_EQ(t.gaps(), 0U);
}

}  // namespace
}  // namespace calib::drivers
