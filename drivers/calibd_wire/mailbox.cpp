// SPDX-License-Identifier: MIT
// Implements the request/response mailbox (see mailbox.hpp).
#include "calibd_wire/mailbox.hpp"

namespace calib::drivers::wire {

void Mailbox::expect(std::uint16_t seq) {
  std::lock_guard lock(mutex_);
  slots_[seq] = Slot{};
}

bool Mailbox::deliver(std::uint16_t seq, Reply reply) {
  {
    std::lock_guard lock(mutex_);
    auto it = slots_.find(seq);
    if (it == slots_.end() || it->second.reply) {
      ++unexpected_;
      return false;
    }
    it->second.reply = std::move(reply);
  }
  cv_.notify_all();
  return true;
}

Result<Reply> Mailbox::wait(std::uint16_t seq, std::chrono::milliseconds timeout) {
  std::unique_lock lock(mutex_);
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  for (;;) {
    auto it = slots_.find(seq);
    if (it == slots_.end()) return fail(ErrorCode::kInternal, "mailbox: wait without expect");
    if (it->second.reply) {
      Reply r = std::move(*it->second.reply);
      slots_.erase(it);
      return r;
    }
    if (failure_) {
      slots_.erase(it);
      return std::unexpected(*failure_);
    }
    if (cv_.wait_until(lock, deadline) == std::cv_status::timeout) {
      auto again = slots_.find(seq);
      if (again != slots_.end() && again->second.reply) continue;
      slots_.erase(seq);
      return fail(ErrorCode::kTimeout, "no reply to request seq " + std::to_string(seq));
    }
  }
}

void Mailbox::cancel(std::uint16_t seq) {
  std::lock_guard lock(mutex_);
  slots_.erase(seq);
}

void Mailbox::fail_all(Error error) {
  {
    std::lock_guard lock(mutex_);
    failure_ = std::move(error);
  }
  cv_.notify_all();
}

std::uint64_t Mailbox::unexpected_replies() const {
  std::lock_guard lock(mutex_);
  return unexpected_;
}

}  // namespace calib::drivers::wire
