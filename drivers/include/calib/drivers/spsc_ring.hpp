// SPDX-License-Identifier: MIT
// Lock-free single-producer single-consumer ring buffer of fixed capacity.
//
// One reader thread per device pushes decoded samples; the event loop pops them. A push
// into a full ring is refused and counted as an overrun (the producer never blocks and
// never overwrites data the consumer has not seen). Capacity is rounded up to a power of
// two; storage is allocated once, at construction.
#pragma once

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <span>

namespace calib::drivers {

template <typename T>
class SpscRing {
 public:
  explicit SpscRing(std::size_t min_capacity)
      : capacity_(round_up_pow2(min_capacity < 2 ? 2 : min_capacity)),
        mask_(capacity_ - 1),
        slots_(std::make_unique<T[]>(capacity_)) {}

  SpscRing(const SpscRing&) = delete;
  SpscRing& operator=(const SpscRing&) = delete;

  // Producer side. Returns false (and counts an overrun) when the ring is full.
  bool try_push(const T& value) noexcept {
    const std::size_t head = head_.load(std::memory_order_relaxed);
    if (head - cached_tail_ == capacity_) {
      cached_tail_ = tail_.load(std::memory_order_acquire);
      if (head - cached_tail_ == capacity_) {
        overruns_.fetch_add(1, std::memory_order_relaxed);
        return false;
      }
    }
    slots_[head & mask_] = value;
    head_.store(head + 1, std::memory_order_release);
    return true;
  }

  // Consumer side. Moves up to out.size() items into `out`; returns how many.
  std::size_t pop_bulk(std::span<T> out) noexcept {
    const std::size_t tail = tail_.load(std::memory_order_relaxed);
    std::size_t available = cached_head_ - tail;
    if (available < out.size()) {  // refresh only when the cached view cannot fill `out`
      cached_head_ = head_.load(std::memory_order_acquire);
      available = cached_head_ - tail;
    }
    const std::size_t n = available < out.size() ? available : out.size();
    for (std::size_t i = 0; i < n; ++i) {
      out[i] = slots_[(tail + i) & mask_];
    }
    tail_.store(tail + n, std::memory_order_release);
    return n;
  }

  bool try_pop(T& out) noexcept { return pop_bulk(std::span<T>(&out, 1)) == 1; }

  std::size_t capacity() const noexcept { return capacity_; }
  // Approximate when called concurrently with push/pop.
  std::size_t size() const noexcept {
    return head_.load(std::memory_order_acquire) - tail_.load(std::memory_order_acquire);
  }
  std::uint64_t overruns() const noexcept { return overruns_.load(std::memory_order_relaxed); }

 private:
  static std::size_t round_up_pow2(std::size_t v) noexcept {
    std::size_t p = 1;
    while (p < v) p <<= 1;
    return p;
  }

  static constexpr std::size_t kLine = 64;  // keep producer and consumer indices on separate lines

  const std::size_t capacity_;
  const std::size_t mask_;
  std::unique_ptr<T[]> slots_;
  alignas(kLine) std::atomic<std::size_t> head_{0};  // written by the producer
  std::size_t cached_tail_ = 0;                      // producer's view of tail_
  alignas(kLine) std::atomic<std::size_t> tail_{0};  // written by the consumer
  std::size_t cached_head_ = 0;                      // consumer's view of head_
  alignas(kLine) std::atomic<std::uint64_t> overruns_{0};
};

}  // namespace calib::drivers
