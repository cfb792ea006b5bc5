// SPDX-License-Identifier: MIT
// The reader thread, ring port and statistics every streaming family shares (see
// streaming_device.hpp). Problem: a device may vanish at any moment, the ring may be full,
// a family's decoder may throw; none of it may block or crash the reader, and the reason a
// device went away must reach the operator. Survives: transport errors and hang-ups (gone,
// with the transport's reason), exceptions from on_bytes() (gone, "reader thread: …"), a full
// ring (counted overrun, the reader never blocks), stop requests while blocked in poll or
// paused between drains (eventfd wake-up). A busy stream is drained every few ms rather than
// once per frame (common/drain_pacer.hpp has the bound).
#include "calib/drivers/streaming_device.hpp"

#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <ctime>

#include "calib/drivers/device_strings.hpp"
#include "common/drain_pacer.hpp"

namespace calib::drivers {
namespace {

std::uint64_t steady_now_us() {
  return static_cast<std::uint64_t>(
      std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
          .count());
}

// Sleeps pause_us, or less when wake_fd becomes readable (stop_reader()).
void pause_unless_woken(int wake_fd, std::uint64_t pause_us) {
  pollfd pfd{wake_fd, POLLIN, 0};
  const timespec ts{static_cast<std::time_t>(pause_us / 1'000'000), static_cast<long>(pause_us % 1'000'000) * 1000};
  while (::ppoll(&pfd, 1, &ts, nullptr) < 0 && errno == EINTR) {
  }
}

}  // namespace

StreamingDevice::StreamingDevice(std::unique_ptr<Transport> transport, std::string family)
    : transport_(std::move(transport)), family_(std::move(family)), name_(transport_->description()) {
  identity_.family = family_;
}

StreamingDevice::~StreamingDevice() {
  stop_reader();
}

Result<void> StreamingDevice::start_reader() {
  wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
  if (wake_fd_ < 0) return fail(ErrorCode::kIo, name_ + ": eventfd failed");
  if (!transport_->is_open()) {
    if (auto r = transport_->open(); !r) return r;
  }
  reader_ = std::thread([this] { reader_main(); });
  return {};
}

void StreamingDevice::stop_reader() noexcept {
  if (reader_.joinable()) {
    stop_.store(true);
    const std::uint64_t one = 1;
    [[maybe_unused]] auto w = ::write(wake_fd_, &one, sizeof one);
    reader_.join();
  }
  if (wake_fd_ >= 0) ::close(wake_fd_);
  wake_fd_ = -1;
  if (transport_) transport_->close();
}

void StreamingDevice::reader_main() noexcept {
  try {
    reader_loop();
  } catch (const std::exception& e) {
    mark_gone(Error{ErrorCode::kInternal, std::string("reader thread: ") + e.what()});
  } catch (...) {
    mark_gone(Error{ErrorCode::kInternal, "reader thread: unknown exception"});
  }
}

void StreamingDevice::reader_loop() {
  std::array<std::uint8_t, 8192> buf{};
  DrainPacer pacer;
  while (!stop_.load(std::memory_order_relaxed)) {
    auto ready = wait_readable(*transport_, wake_fd_, 200);
    if (!ready) {
      mark_gone(ready.error());
      return;
    }
    if (!*ready) continue;
    std::size_t drained = 0;
    for (int burst = 0; burst < 16; ++burst) {  // drain, then go back to poll
      auto n = transport_->read(buf);
      if (!n) {
        mark_gone(n.error());
        return;
      }
      if (*n == 0) break;
      drained += *n;
      on_bytes(std::span<const std::uint8_t>(buf.data(), *n));
      if (*n < buf.size()) break;
    }
    // Only an attached stream is paused: probes and request/reply exchanges stay prompt.
    if (const std::uint64_t pause_us = pacer.after_drain(drained, steady_now_us(), streaming()); pause_us > 0) {
      pause_unless_woken(wake_fd_, pause_us);
    }
  }
}

Result<void> StreamingDevice::start_stream(SampleRing& ring) {
  if (gone_.load()) return std::unexpected(gone_error());
  {
    std::lock_guard lock(ring_mutex_);
    ring_ = &ring;
    overrun_base_ = ring.overruns();
    seq_.reset();
    limits_ = caps_;
    rate_ = RateMonitor{};
  }
  declared_hz_.store(caps_.rate_hz);
  if (auto r = on_stream_start(); !r) {
    std::lock_guard lock(ring_mutex_);
    ring_ = nullptr;
    return r;
  }
  return {};
}

Result<void> StreamingDevice::stop_stream() {
  Result<void> out;
  if (!gone_.load()) out = on_stream_stop();
  std::lock_guard lock(ring_mutex_);
  ring_ = nullptr;
  return out;
}

StreamStats StreamingDevice::stats() const {
  StreamStats s;
  s.samples_received = received_.load(std::memory_order_relaxed);
  s.sequence_gaps = gaps_.load(std::memory_order_relaxed);
  s.ring_overruns = overruns_.load(std::memory_order_relaxed);
  s.frames_rejected = rejected_.load(std::memory_order_relaxed);
  s.bytes_discarded = discarded_.load(std::memory_order_relaxed);
  s.samples_out_of_range = out_of_range_.load(std::memory_order_relaxed);
  s.frames_rejected += s.samples_out_of_range;
  s.rate_excess_windows = rate_excess_.load(std::memory_order_relaxed);
  return s;
}

std::vector<std::string> StreamingDevice::warnings() const {
  std::vector<std::string> out;
  if (!identity_note_.empty()) out.push_back("identity strings sanitised: " + identity_note_);
  if (const std::uint64_t w = rate_excess_.load(); w > 0) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "streams faster than declared: %.0f Hz against %u Hz (%llu s at >= 2x)",
                  excess_hz_.load(), declared_hz_.load(), static_cast<unsigned long long>(w));
    out.emplace_back(buf);
  }
  const std::uint64_t bad = out_of_range_.load();
  if (bad > 0) {
    out.push_back(std::to_string(bad) + " samples beyond the declared full range were dropped");
  }
  return out;
}

void StreamingDevice::set_identity(Identity id) {
  identity_note_ = clean_identity(id);
  identity_ = std::move(id);
}

void StreamingDevice::set_declared_rate(std::uint32_t rate_hz) {
  caps_.rate_hz = rate_hz;
  declared_hz_.store(rate_hz);
}

void StreamingDevice::push_samples(std::span<const Sample> samples) {
  std::lock_guard lock(ring_mutex_);
  if (ring_ == nullptr) return;  // not streaming: stale samples are dropped
  std::uint64_t gaps = 0;
  std::uint64_t implausible = 0;
  for (const Sample& s : samples) {
    gaps += seq_.observe(s.seq);  // a dropped implausible sample is not a sequence gap
    if (!sample_plausible(s, limits_)) {
      ++implausible;
      continue;
    }
    ring_->try_push(s);
  }
  if (implausible != 0) out_of_range_.fetch_add(implausible, std::memory_order_relaxed);
  if (rate_.observe(samples.size(), steady_now_us(), declared_hz_.load(std::memory_order_relaxed))) {
    rate_excess_.store(rate_.excess_windows(), std::memory_order_relaxed);
    excess_hz_.store(rate_.last_excess_hz(), std::memory_order_relaxed);
  }
  received_.fetch_add(samples.size(), std::memory_order_relaxed);
  if (gaps != 0) gaps_.fetch_add(gaps, std::memory_order_relaxed);
  overruns_.store(ring_->overruns() - overrun_base_, std::memory_order_relaxed);
}

bool StreamingDevice::streaming() const {
  std::lock_guard lock(ring_mutex_);
  return ring_ != nullptr;
}

void StreamingDevice::set_framing_counts(std::uint64_t rejected, std::uint64_t discarded) {
  rejected_.store(rejected, std::memory_order_relaxed);
  discarded_.store(discarded, std::memory_order_relaxed);
}

void StreamingDevice::mark_gone(const Error& why) {
  {
    std::lock_guard lock(gone_mutex_);
    if (gone_.load()) return;
    gone_reason_ = why.message;
    gone_.store(true);
  }
  on_gone(why);
}

std::string StreamingDevice::gone_reason() const {
  std::lock_guard lock(gone_mutex_);
  return gone_reason_;
}

Error StreamingDevice::gone_error() const {
  const std::string why = gone_reason();
  return Error{ErrorCode::kDeviceGone, name_ + ": device gone" + (why.empty() ? "" : " (" + why + ")")};
}

Error StreamingDevice::unsupported(const std::string& what) const {
  return Error{ErrorCode::kUnsupported, family_ + ": " + what};
}

Result<void> StreamingDevice::set_rate(std::uint32_t) {
  return std::unexpected(unsupported("the rate is set on the device itself"));
}

Result<void> StreamingDevice::set_output_mode(OutputMode mode) {
  if (mode == OutputMode::kRaw) return {};
  return std::unexpected(unsupported("no device-side calibrated output"));
}

Result<CalibrationState> StreamingDevice::read_calibration() {
  return std::unexpected(unsupported("the device stores no calibration, it is kept host-side"));
}

Result<CalibrationState> StreamingDevice::write_calibration(const Calibration&, std::uint32_t) {
  return std::unexpected(unsupported("the device stores no calibration, it is kept host-side"));
}

}  // namespace calib::drivers
