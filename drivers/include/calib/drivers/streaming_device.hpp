// SPDX-License-Identifier: MIT
// The common base of streaming device families: it owns the transport, the one reader thread
// (start, wake, stop, exceptions), the ring port (attach/detach, sequence gaps, overruns),
// the statistics, the "gone" state with its reason, and the "unsupported" defaults of every
// Device operation a family may not have. A family supplies on_bytes() (decode, then
// push_samples() / deliver its replies) and overrides only what its device can do.
//
// Threading: on_bytes() and on_gone() run on the reader thread. push_samples() may only be
// called from there. A family's destructor must call stop_reader() first (the reader calls
// into the family's members); the base destructor calls it again as a guard.
#pragma once

#include <atomic>
#include <memory>
#include <mutex>
#include <span>
#include <string>
#include <thread>

#include "calib/drivers/device.hpp"
#include "calib/drivers/plausibility.hpp"
#include "calib/drivers/seq_tracker.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers {

class StreamingDevice : public Device {
 public:
  ~StreamingDevice() override;

  const Identity& identity() const override { return identity_; }
  const Capabilities& capabilities() const override { return caps_; }

  // Attaches the ring, then on_stream_start(); detaches again when that fails.
  Result<void> start_stream(SampleRing& ring) override;
  // on_stream_stop() (skipped once gone), then detaches the ring.
  Result<void> stop_stream() override;
  StreamStats stats() const override;
  bool gone() const override { return gone_.load(); }
  std::vector<std::string> warnings() const override;

  // Defaults: kUnsupported naming the family; raw output is accepted (it is what arrives).
  Result<void> set_rate(std::uint32_t rate_hz) override;
  Result<void> set_output_mode(OutputMode mode) override;
  Result<CalibrationState> read_calibration() override;
  Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) override;

 protected:
  StreamingDevice(std::unique_ptr<Transport> transport, std::string family);

  // Opens the transport if needed and starts the reader thread.
  Result<void> start_reader();
  // Wakes and joins the reader, then closes the transport. Idempotent.
  void stop_reader() noexcept;

  // Reader thread: bytes just read from the transport.
  virtual void on_bytes(std::span<const std::uint8_t> bytes) = 0;
  // Reader thread (or a writer that saw the device vanish), once: the device is gone.
  virtual void on_gone(const Error& why) { (void)why; }
  // Family-side stream control around the ring attach/detach (default: nothing to send).
  virtual Result<void> on_stream_start() { return {}; }
  virtual Result<void> on_stream_stop() { return {}; }

  // Sets identity_ with every string cleaned (device_strings.hpp); a note for the operator
  // is kept in warnings(). Call before the device is handed out (during open/probe).
  void set_identity(Identity id);
  // Records a rate the device now runs at (after set_rate): caps_.rate_hz and the rate check.
  void set_declared_rate(std::uint32_t rate_hz);

  // Reader thread: pushes into the attached ring (dropped when none is attached, so stale
  // samples never reach a new stream), counts received samples, sequence gaps and overruns.
  // A sample beyond the declared full range (plausibility.hpp) is counted and dropped; a
  // stream at >= 2x the declared rate raises a warning.
  void push_samples(std::span<const Sample> samples);
  void push_sample(const Sample& sample) { push_samples(std::span<const Sample>(&sample, 1)); }
  bool streaming() const;

  // Framing statistics: add_* for families that count themselves, set_framing_counts for
  // families whose decoder keeps totals.
  void add_rejected(std::uint64_t n) { rejected_.fetch_add(n, std::memory_order_relaxed); }
  void add_discarded(std::uint64_t n) { discarded_.fetch_add(n, std::memory_order_relaxed); }
  void set_framing_counts(std::uint64_t rejected, std::uint64_t discarded);

  // Marks the device gone (first reason wins) and calls on_gone().
  void mark_gone(const Error& why);
  std::string gone_reason() const;
  // "<family>: device gone (<reason>)" as an error value.
  Error gone_error() const;
  Error unsupported(const std::string& what) const;

  Transport& transport() { return *transport_; }
  const std::string& name() const { return name_; }
  const std::string& family() const { return family_; }

  Identity identity_;
  Capabilities caps_;

 private:
  void reader_main() noexcept;
  void reader_loop();

  std::unique_ptr<Transport> transport_;
  std::string family_;
  std::string name_;
  int wake_fd_ = -1;
  std::thread reader_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> gone_{false};
  mutable std::mutex gone_mutex_;
  std::string gone_reason_;

  mutable std::mutex ring_mutex_;  // guards ring_, overrun_base_, seq_
  SampleRing* ring_ = nullptr;
  std::uint64_t overrun_base_ = 0;
  SeqTracker seq_;
  Capabilities limits_;  // caps_ as of start_stream (the reader never reads caps_ itself)
  RateMonitor rate_;
  std::string identity_note_;  // set during open, read-only afterwards

  std::atomic<std::uint64_t> received_{0};
  std::atomic<std::uint64_t> gaps_{0};
  std::atomic<std::uint64_t> overruns_{0};
  std::atomic<std::uint64_t> rejected_{0};
  std::atomic<std::uint64_t> discarded_{0};
  std::atomic<std::uint64_t> out_of_range_{0};
  std::atomic<std::uint64_t> rate_excess_{0};
  std::atomic<double> excess_hz_{0.0};
  std::atomic<std::uint32_t> declared_hz_{0};
};

}  // namespace calib::drivers
