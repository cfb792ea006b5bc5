// SPDX-License-Identifier: MIT
// The WitMotion device class (WT901/JY901/HWT905 class, 0x55 packets). Problem: the stream has
// no sequence numbers, no serial number and no acknowledgements; a register read is answered
// by a 0x5F packet that does not say which register was asked for, interleaved with the data
// packets. The reader thread feeds the PacketParser (slides one byte on a bad header or sum,
// counted as discarded/rejected), pushes each 0x51 accel packet as a sample numbered by the
// host (gaps are invisible in this family, as in text-stream) and hands 0x5F replies to the
// one outstanding register read (reads are serialised; a late reply to a timed-out read is
// dropped because every read first clears the slot). Identification at open: the version
// register (0x2E) must answer within reply_ms; then RRATE (0x03), ACCRANGE (0x21) and the
// accel offset registers (0x05–0x07) are read. Samples are de-calibrated when the offset
// register's unit is known (option offset_lsb_counts, or measured by a write-back):
// raw = output + offset·unit, since the device outputs measured − offset.
// write_calibration: the unit, unless given, is measured on the device
// (AXOFFSET at +N and −N for kUnitSamples packets each, then restored; the writes follow an
// unlock, as the device ignores them otherwise and sends no ACK), the bias becomes the three
// offset registers, written with unlock + save, and the registers are read back. A session
// writes while it streams: no sample reaches the ring while the offsets move (from the first
// register write until the read back), so no pose or verification sees a half-written state.
#include "witmotion/witmotion_device.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "calib/drivers/streaming_device.hpp"
#include "witmotion/packets.hpp"

namespace calib::drivers::witmotion {
namespace {

class WitMotionDevice final : public StreamingDevice {
 public:
  WitMotionDevice(std::unique_ptr<Transport> transport, WitMotionOptions options)
      : StreamingDevice(std::move(transport), "witmotion"),
        options_(std::move(options)),
        lsb_counts_(options_.offset_lsb_counts) {}
  ~WitMotionDevice() override { stop_reader(); }

  Result<void> start() {
    if (auto r = start_reader(); !r) return r;
    auto version = read_registers(kRegVersion);
    if (!version) return fail(version.error().code, name() + ": identify: " + version.error().message);
    auto rate = read_registers(kRegRrate);
    if (!rate) return fail(rate.error().code, name() + ": read RRATE: " + rate.error().message);
    auto range = read_registers(kRegAccRange);
    if (!range) return fail(range.error().code, name() + ": read ACCRANGE: " + range.error().message);
    auto offsets = read_offsets();
    if (!offsets) return std::unexpected(offsets.error());
    const double range_g = accel_range_g((*range)[0]).value_or(16.0);
    char fw[16];
    std::snprintf(fw, sizeof fw, "0x%04X", (*version)[0]);
    set_identity(Identity{"witmotion", "WitMotion", "WT901 class", options_.serial, fw});
    caps_.temperature = true;
    caps_.flash_calibration = true;  // the offsets (plan_storage says what stays host-side)
    caps_.range_g = static_cast<std::uint16_t>(range_g);
    caps_.counts_per_g = 32768.0 / range_g;
    if (auto hz = rate_hz(static_cast<std::uint8_t>((*rate)[0]))) {
      caps_.rate_hz = static_cast<std::uint32_t>(*hz);
      caps_.rates_hz = {caps_.rate_hz};
    }
    std::lock_guard lock(mutex_);
    offsets_ = *offsets;
    return {};
  }

  Result<CalibrationState> read_calibration() override {
    auto offsets = read_offsets();
    if (!offsets) return std::unexpected(offsets.error());
    {
      std::lock_guard lock(mutex_);
      offsets_ = *offsets;
    }
    return calibration_from_offsets(*offsets, lsb_counts(), caps_.counts_per_g);
  }

  StoragePlan plan_storage(const Calibration& wanted) const override { return plan_offsets_only(wanted); }

  Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) override {
    (void)generation;  // the device keeps none
    holding_ = true;
    struct Release {
      std::atomic<bool>& flag;
      ~Release() { flag = false; }
    } release{holding_};
    double unit = lsb_counts();
    if (!(unit > 0.0)) {
      auto measured = measure_unit();
      if (!measured) return fail(measured.error().code, "stage: measure the offset unit: " + measured.error().message);
      unit = *measured;
      std::lock_guard lock(mutex_);
      lsb_counts_ = unit;
    }
    std::array<std::int16_t, 3> regs{};
    for (std::size_t i = 0; i < 3; ++i) {
      auto r = offset_register_for(value.bias[i], unit);
      if (!r) return fail(r.error().code, "record: axis " + std::to_string(i) + ": " + r.error().message);
      regs[i] = *r;
    }
    if (auto w = transport().write(offset_write_sequence(regs), options_.reply_ms); !w) {
      return fail(w.error().code, "stage: " + w.error().message);
    }
    auto back = read_offsets();
    if (!back) return fail(back.error().code, "readback: " + back.error().message);
    if (*back != regs) return fail(ErrorCode::kVerifyFailed, "readback: the offset registers did not take the values");
    {
      std::lock_guard lock(mutex_);
      offsets_ = *back;
    }
    return calibration_from_offsets(*back, unit, caps_.counts_per_g);
  }

 private:
  static constexpr std::int16_t kUnitStep = 400;    // register LSB moved each way
  static constexpr std::uint64_t kUnitSamples = 8;  // packets averaged per step
  static constexpr int kSettleMs = 150;             // packets in flight after a write are skipped

  double lsb_counts() {
    std::lock_guard lock(mutex_);
    return lsb_counts_;
  }

  // Mean X output with AXOFFSET at base ± kUnitStep, then base again.
  Result<double> measure_unit() {
    auto base = read_offsets();
    if (!base) return std::unexpected(base.error());
    std::array<double, 2> x{};
    for (std::size_t k = 0; k < 2; ++k) {
      const auto v = static_cast<std::int16_t>((*base)[0] + (k == 0 ? kUnitStep : -kUnitStep));
      auto m = mean_x_after(v);
      if (!m) {
        (void)write_ax((*base)[0]);
        return std::unexpected(m.error());
      }
      x[k] = *m;
    }
    if (auto w = write_ax((*base)[0]); !w) return std::unexpected(w.error());
    return offset_counts_per_lsb(2 * kUnitStep, x[0] - x[1]);
  }

  Result<void> write_ax(std::int16_t v) {
    std::vector<std::uint8_t> seq;
    const auto u = unlock();
    const auto w = write_register(kRegAxOffset, static_cast<std::uint16_t>(v));
    seq.insert(seq.end(), u.begin(), u.end());
    seq.insert(seq.end(), w.begin(), w.end());
    return transport().write(seq, options_.reply_ms);
  }

  Result<double> mean_x_after(std::int16_t ax_register) {
    if (auto w = write_ax(ax_register); !w) return std::unexpected(w.error());
    std::this_thread::sleep_for(std::chrono::milliseconds(kSettleMs));
    std::unique_lock lock(mutex_);
    sum_x_ = 0.0;
    n_x_ = 0;
    const int wait_ms =
        3000 + static_cast<int>(kUnitSamples) * 1000 / std::max<int>(1, static_cast<int>(caps_.rate_hz));
    if (!reply_cv_.wait_for(lock, std::chrono::milliseconds(wait_ms),
                            [this] { return n_x_ >= kUnitSamples || gone(); }) ||
        gone()) {
      return fail(ErrorCode::kTimeout, "no accel packets while measuring");
    }
    return sum_x_ / static_cast<double>(n_x_);
  }

  Result<std::array<std::int16_t, 3>> read_offsets() {
    auto r = read_registers(kRegAxOffset);
    if (!r) return fail(r.error().code, name() + ": read offsets: " + r.error().message);
    return std::array<std::int16_t, 3>{static_cast<std::int16_t>((*r)[0]), static_cast<std::int16_t>((*r)[1]),
                                       static_cast<std::int16_t>((*r)[2])};
  }

  // One register read (four registers from `reg`), re-sent once per third of reply_ms.
  Result<std::array<std::uint16_t, 4>> read_registers(std::uint8_t reg) {
    std::lock_guard serial(request_mutex_);
    std::unique_lock lock(mutex_);
    reply_.reset();
    const auto cmd = read_register(reg);
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.reply_ms);
    for (int attempt = 0; attempt < 3 && !reply_; ++attempt) {
      lock.unlock();
      auto w = transport().write(cmd, options_.reply_ms);
      lock.lock();
      if (!w) return std::unexpected(w.error());
      const auto slice =
          std::min(end, std::chrono::steady_clock::now() + std::chrono::milliseconds(options_.reply_ms / 3));
      reply_cv_.wait_until(lock, slice, [this] { return reply_.has_value() || gone(); });
      if (gone()) return std::unexpected(gone_error());
    }
    if (!reply_) {
      return fail(ErrorCode::kTimeout, "no 0x5F reply to the read of register 0x" + hex(reg) + " within " +
                                           std::to_string(options_.reply_ms) + " ms");
    }
    return *reply_;
  }

  static std::string hex(std::uint8_t v) {
    char b[4];
    std::snprintf(b, sizeof b, "%02X", v);
    return b;
  }

  void on_gone(const Error&) override {
    std::lock_guard lock(mutex_);
    reply_cv_.notify_all();
  }

  void on_bytes(std::span<const std::uint8_t> bytes) override {
    parser_.feed(bytes, [this](const Packet& p) { on_packet(p); });
    set_framing_counts(parser_.stats().checksum_errors, parser_.stats().bytes_discarded);
  }

  void on_packet(const Packet& p) {
    if (p.type == kRegisterRead) {
      auto regs = decode_register_read(p);
      if (!regs) return;
      std::lock_guard lock(mutex_);
      reply_ = *regs;
      reply_cv_.notify_all();
      return;
    }
    if (p.type != kAccel) return;
    auto counts = accel_counts(p);
    if (!counts) return;
    std::array<std::int16_t, 3> offsets{};
    double unit = 0.0;
    {
      std::lock_guard lock(mutex_);
      offsets = offsets_;
      unit = lsb_counts_;
      sum_x_ += (*counts)[0];
      if (++n_x_ == kUnitSamples) reply_cv_.notify_all();
    }
    if (!streaming() || holding_) return;  // held back while a write moves the offsets
    Sample s;
    s.seq = next_seq_++;
    s.t_us = static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now().time_since_epoch())
            .count());
    for (std::size_t i = 0; i < 3; ++i) {
      s.accel[i] = static_cast<std::int32_t>(std::lround((*counts)[i] + offsets[i] * unit));
    }
    s.temp_centi_c = p.words[3];
    s.flags = kSampleHasTemp;
    push_sample(s);
  }

  WitMotionOptions options_;
  std::mutex request_mutex_;  // one register read at a time
  std::mutex mutex_;          // guards reply_, offsets_, lsb_counts_, sum_x_, n_x_
  std::condition_variable reply_cv_;
  std::optional<std::array<std::uint16_t, 4>> reply_;
  std::array<std::int16_t, 3> offsets_{};
  double lsb_counts_ = 0.0;  // counts per offset LSB: the option, or measured
  double sum_x_ = 0.0;       // X output since the last reset (unit measurement)
  std::uint64_t n_x_ = 0;
  std::atomic<bool> holding_{false};  // a write runs: samples are not pushed

  // Reader thread only.
  PacketParser parser_;
  std::uint32_t next_seq_ = 0;
};

}  // namespace

Result<std::unique_ptr<Device>> open_witmotion_device(std::unique_ptr<Transport> transport, WitMotionOptions options) {
  if (!transport) return fail(ErrorCode::kInvalidArgument, "witmotion: no transport");
  if (options.serial.empty()) {
    return fail(ErrorCode::kInvalidArgument,
                "witmotion: the device reports no serial number: configure one (serial=...)");
  }
  auto dev = std::make_unique<WitMotionDevice>(std::move(transport), std::move(options));
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace calib::drivers::witmotion
