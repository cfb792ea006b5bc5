// SPDX-License-Identifier: MIT
// Byte-stream Transport over a PacketLink (see packet_transport.hpp). Problem: libusb and
// hidapi deliver data by callback or blocking call, not through a pollable fd. Survives: the
// link reporting the device gone (bytes already buffered are still delivered, then
// kDeviceGone), a consumer that falls behind (the buffer is bounded; excess bytes are
// dropped and a 0x00 delimiter inserted so the decoder rejects only the torn frame),
// open/close cycles (the pump thread is joined and the eventfd closed on every close()).
#include "calib/drivers/packet_transport.hpp"

#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstring>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

namespace calib::drivers {
namespace {

class PacketTransport final : public Transport {
 public:
  PacketTransport(std::unique_ptr<PacketLink> link, std::size_t buffer_bytes)
      : link_(std::move(link)), capacity_(buffer_bytes) {}
  ~PacketTransport() override { close(); }

  Result<void> open() override {
    if (event_fd_ >= 0) return {};
    if (auto r = link_->open(); !r) return r;
    event_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (event_fd_ < 0) {
      link_->close();
      return fail(ErrorCode::kIo, "eventfd failed");
    }
    {
      std::lock_guard lock(mutex_);
      buffer_.clear();
      head_ = 0;
      gone_.reset();
    }
    stop_.store(false);
    pump_ = std::thread([this] { pump_main(); });
    return {};
  }

  void close() noexcept override {
    if (event_fd_ < 0) return;
    stop_.store(true);
    if (pump_.joinable()) pump_.join();
    link_->close();
    ::close(event_fd_);
    event_fd_ = -1;
  }

  bool is_open() const noexcept override { return event_fd_ >= 0; }

  Result<std::size_t> read(std::span<std::uint8_t> out) override {
    if (event_fd_ < 0) return fail(ErrorCode::kState, description() + ": not open");
    std::lock_guard lock(mutex_);
    const std::size_t available = buffer_.size() - head_;
    if (available == 0) {
      if (gone_) return std::unexpected(*gone_);
      return std::size_t{0};
    }
    const std::size_t n = std::min(available, out.size());
    std::memcpy(out.data(), buffer_.data() + head_, n);
    head_ += n;
    if (head_ == buffer_.size()) {
      buffer_.clear();
      head_ = 0;
      if (!gone_) {  // nothing left to report: make the eventfd unreadable again
        std::uint64_t v = 0;
        [[maybe_unused]] auto r = ::read(event_fd_, &v, sizeof v);
      }
    }
    return n;
  }

  Result<void> write(std::span<const std::uint8_t> bytes, int timeout_ms) override {
    if (event_fd_ < 0) return fail(ErrorCode::kState, description() + ": not open");
    {
      std::lock_guard lock(mutex_);
      if (gone_) return std::unexpected(*gone_);
    }
    std::lock_guard send_lock(send_mutex_);
    return link_->send(bytes, timeout_ms);
  }

  Result<void> set_line_params(const LineParams&) override { return {}; }
  int native_handle() const noexcept override { return event_fd_; }
  std::string description() const override { return link_->description(); }

 private:
  void signal() noexcept {
    const std::uint64_t one = 1;
    [[maybe_unused]] auto w = ::write(event_fd_, &one, sizeof one);
  }

  void pump_main() noexcept {
    std::array<std::uint8_t, 16384> chunk{};
    while (!stop_.load()) {
      Result<std::size_t> n = fail(ErrorCode::kInternal, "unset");
      try {
        n = link_->receive(chunk, 50);
      } catch (...) {
        n = fail(ErrorCode::kInternal, description() + ": link threw");
      }
      std::lock_guard lock(mutex_);
      if (!n) {
        gone_ = n.error().code == ErrorCode::kDeviceGone ? n.error() : Error{ErrorCode::kDeviceGone, n.error().message};
        signal();
        return;
      }
      if (*n == 0) continue;
      if (head_ > 0 && head_ * 2 >= buffer_.size()) {  // compact the consumed front
        buffer_.erase(buffer_.begin(), buffer_.begin() + static_cast<long>(head_));
        head_ = 0;
      }
      const std::size_t held = buffer_.size() - head_;
      if (held + *n > capacity_) {  // consumer behind: drop, and delimit the torn frame
        if (buffer_.empty() || buffer_.back() != 0) buffer_.push_back(0);
      } else {
        buffer_.insert(buffer_.end(), chunk.begin(), chunk.begin() + static_cast<long>(*n));
      }
      signal();
    }
  }

  std::unique_ptr<PacketLink> link_;
  const std::size_t capacity_;
  int event_fd_ = -1;
  std::thread pump_;
  std::atomic<bool> stop_{false};
  mutable std::mutex mutex_;
  std::mutex send_mutex_;
  std::vector<std::uint8_t> buffer_;
  std::size_t head_ = 0;
  std::optional<Error> gone_;
};

}  // namespace

std::unique_ptr<Transport> make_packet_transport(std::unique_ptr<PacketLink> link, std::size_t buffer_bytes) {
  return std::make_unique<PacketTransport>(std::move(link), buffer_bytes);
}

}  // namespace calib::drivers
