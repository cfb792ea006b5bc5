// SPDX-License-Identifier: MIT
// Routes replies from the device's reader thread to the thread that sent the request.
// Problem: replies arrive interleaved with sample frames on the reader thread, possibly
// late (after the caller timed out and retried) or never (device gone). Each request
// registers its 16-bit sequence number before sending; the reader delivers by sequence;
// unexpected or late replies are dropped and counted; fail_all() wakes every waiter when
// the device vanishes, so no caller waits for a reply that cannot come.
#pragma once

#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <map>
#include <mutex>
#include <optional>
#include <vector>

#include "calib/proto/wire.hpp"
#include "calib/result.hpp"

namespace calib::drivers::wire {

struct Reply {
  proto::MsgType type{};
  std::vector<std::uint8_t> payload;
};

class Mailbox {
 public:
  // Registers interest in the reply to `seq`; call before sending the request.
  void expect(std::uint16_t seq);
  // Called by the reader thread. False (and counted) when nobody waits for `seq`.
  bool deliver(std::uint16_t seq, Reply reply);
  // Waits for the reply to `seq` until `timeout`; always unregisters `seq`.
  Result<Reply> wait(std::uint16_t seq, std::chrono::milliseconds timeout);
  void cancel(std::uint16_t seq);
  // Every current and future wait() fails with `error` (device gone).
  void fail_all(Error error);
  std::uint64_t unexpected_replies() const;

 private:
  struct Slot {
    std::optional<Reply> reply;
  };
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  std::map<std::uint16_t, Slot> slots_;
  std::optional<Error> failure_;
  std::uint64_t unexpected_ = 0;
};

}  // namespace calib::drivers::wire
