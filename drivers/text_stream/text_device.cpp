// The text-stream device class. Problem: a read-only text source has no framing but
// newlines, no sequence numbers and no identity. The reader thread assembles lines (a line
// longer than kMaxLine is discarded up to its newline and counted), parses and converts
// each, numbers accepted samples itself (so sequence gaps are always 0: loss upstream of
// the host is invisible in this family, which docs/drivers.md states) and pushes them into
// the ring while streaming. Survives: torn first line, CRLF, junk lines (counted as
// rejected), EOF or hang-up (reported gone), a full ring (counted overrun).
#include <sys/eventfd.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <thread>

#include "calib/drivers/text_stream.hpp"

namespace calib::drivers {
namespace {

constexpr std::size_t kMaxLine = 256;

class TextStreamDevice final : public Device {
 public:
  TextStreamDevice(std::unique_ptr<Transport> transport, TextStreamOptions options)
      : transport_(std::move(transport)), options_(std::move(options)) {
    identity_ = Identity{"text-stream", options_.vendor, options_.model, options_.serial, ""};
    caps_.counts_per_g = text_counts_per_g(options_.format);
    caps_.rate_hz = options_.rate_hz;
    if (options_.rate_hz != 0) caps_.rates_hz = {options_.rate_hz};
  }
  ~TextStreamDevice() override {
    if (reader_.joinable()) {
      stop_.store(true);
      const std::uint64_t one = 1;
      [[maybe_unused]] auto w = ::write(wake_fd_, &one, sizeof one);
      reader_.join();
    }
    if (wake_fd_ >= 0) ::close(wake_fd_);
    transport_->close();
  }

  Result<void> start() {
    wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (wake_fd_ < 0) return fail(ErrorCode::kIo, "eventfd failed");
    if (!transport_->is_open()) {
      if (auto r = transport_->open(); !r) return r;
    }
    t0_ = std::chrono::steady_clock::now();
    reader_ = std::thread([this] { reader_main(); });
    if (options_.probe_timeout_ms <= 0) return {};
    std::unique_lock lock(probe_mutex_);
    const bool ok = probe_cv_.wait_for(lock, std::chrono::milliseconds(options_.probe_timeout_ms),
                                       [this] { return lines_ok_ > 0 || gone_.load(); });
    if (lines_ok_ > 0) return {};
    if (ok && gone_.load()) {
      return fail(ErrorCode::kDeviceGone, transport_->description() + ": gone before the first sample line");
    }
    return fail(ErrorCode::kTimeout, transport_->description() + ": no parsable sample line within " +
                                         std::to_string(options_.probe_timeout_ms) + " ms");
  }

  const Identity& identity() const override { return identity_; }
  const Capabilities& capabilities() const override { return caps_; }

  Result<void> start_stream(SampleRing& ring) override {
    if (gone_.load()) return fail(ErrorCode::kDeviceGone, transport_->description() + ": gone");
    std::lock_guard lock(ring_mutex_);
    ring_ = &ring;
    overrun_base_ = ring.overruns();
    return {};
  }
  Result<void> stop_stream() override {
    std::lock_guard lock(ring_mutex_);
    ring_ = nullptr;
    return {};
  }
  StreamStats stats() const override {
    StreamStats s;
    s.samples_received = received_.load(std::memory_order_relaxed);
    s.ring_overruns = overruns_.load(std::memory_order_relaxed);
    s.frames_rejected = rejected_.load(std::memory_order_relaxed);
    s.bytes_discarded = discarded_.load(std::memory_order_relaxed);
    return s;
  }
  bool gone() const override { return gone_.load(); }

  Result<void> set_rate(std::uint32_t) override {
    return fail(ErrorCode::kUnsupported, "text-stream: rate is set on the device itself");
  }
  Result<void> set_output_mode(proto::OutputMode mode) override {
    if (mode == proto::OutputMode::kRaw) return {};
    return fail(ErrorCode::kUnsupported, "text-stream: no device-side calibrated output");
  }
  Result<proto::CalInfo> read_calibration() override {
    return fail(ErrorCode::kUnsupported, "text-stream: read-only stream, calibration is host-side");
  }
  Result<proto::CalInfo> write_calibration(const cal_record&) override {
    return fail(ErrorCode::kUnsupported, "text-stream: read-only stream, calibration is kept host-side and exported");
  }

 private:
  void reader_main() noexcept {
    try {
      reader_loop();
    } catch (...) {
      gone_.store(true);
    }
    probe_cv_.notify_all();
  }

  void reader_loop() {
    std::array<std::uint8_t, 4096> buf{};
    while (!stop_.load(std::memory_order_relaxed)) {
      auto ready = wait_readable(*transport_, wake_fd_, 200);
      if (!ready) break;
      if (!*ready) continue;
      auto n = transport_->read(buf);
      if (!n) break;
      for (std::size_t i = 0; i < *n; ++i) on_byte(static_cast<char>(buf[i]));
    }
    gone_.store(true);
  }

  void on_byte(char c) {
    if (c != '\n') {
      if (line_.size() < kMaxLine) {
        line_.push_back(c);
      } else {
        overlong_ = true;
        discarded_.fetch_add(1, std::memory_order_relaxed);
      }
      return;
    }
    if (overlong_) {
      discarded_.fetch_add(line_.size() + 1, std::memory_order_relaxed);
      rejected_.fetch_add(1, std::memory_order_relaxed);
    } else {
      on_line(line_);
    }
    line_.clear();
    overlong_ = false;
  }

  void on_line(std::string_view text) {
    auto parsed = parse_text_line(text);
    if (!parsed) {
      if (parsed.error().code != ErrorCode::kNotFound) rejected_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    auto accel = text_accel_to_fixed(*parsed, options_.format);
    if (!accel) {
      rejected_.fetch_add(1, std::memory_order_relaxed);
      return;
    }
    push(*parsed, *accel);
    if (lines_ok_ == 0) {  // after push: a line seen during the probe never reaches a ring
      std::lock_guard lock(probe_mutex_);
      lines_ok_ = 1;
      probe_cv_.notify_all();
    }
  }

  void push(const TextLine& parsed, const std::array<std::int32_t, 3>& accel) {
    std::lock_guard lock(ring_mutex_);
    if (ring_ == nullptr) return;
    proto::Sample s;
    s.seq = next_seq_++;
    s.accel = accel;
    auto t = text_time_to_us(parsed, options_.format);
    s.t_us = t ? *t
               : static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::microseconds>(
                                                std::chrono::steady_clock::now() - t0_)
                                                .count());
    ring_->try_push(s);
    received_.fetch_add(1, std::memory_order_relaxed);
    overruns_.store(ring_->overruns() - overrun_base_, std::memory_order_relaxed);
  }

  std::unique_ptr<Transport> transport_;
  TextStreamOptions options_;
  Identity identity_;
  Capabilities caps_;
  int wake_fd_ = -1;
  std::thread reader_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> gone_{false};
  std::chrono::steady_clock::time_point t0_;

  std::mutex probe_mutex_;
  std::condition_variable probe_cv_;
  int lines_ok_ = 0;  // guarded by probe_mutex_ for the waiter; written once by the reader

  std::string line_;
  bool overlong_ = false;
  std::mutex ring_mutex_;
  SampleRing* ring_ = nullptr;
  std::uint64_t overrun_base_ = 0;
  std::uint32_t next_seq_ = 0;

  std::atomic<std::uint64_t> received_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<std::uint64_t> discarded_{0};
};

}  // namespace

Result<std::unique_ptr<Device>> open_text_stream_device(std::unique_ptr<Transport> transport,
                                                        TextStreamOptions options) {
  if (!transport) return fail(ErrorCode::kInvalidArgument, "text-stream: no transport");
  if (options.serial.empty()) {
    return fail(ErrorCode::kInvalidArgument, "text-stream: a serial number must be configured (serial=...)");
  }
  if (options.format.units == TextUnits::kCounts && !(options.format.counts_per_g > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "text-stream: units=counts needs counts_per_g=...");
  }
  auto dev = std::make_unique<TextStreamDevice>(std::move(transport), std::move(options));
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace calib::drivers
