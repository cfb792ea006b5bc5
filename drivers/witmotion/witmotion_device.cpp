// SPDX-License-Identifier: MIT
// The WitMotion device class (WT901/JY901/HWT905 class, 0x55 packets). Problem: the stream has
// no sequence numbers, no serial number and no acknowledgements; a register read is answered
// by a 0x5F packet that does not say which register was asked for, interleaved with the data
// packets. The reader thread feeds the PacketParser (slides one byte on a bad header or sum,
// counted as discarded/rejected), pushes each 0x51 accel packet as a sample numbered by the
// host (gaps are invisible in this family, as in text-stream) and hands 0x5F replies to the
// one outstanding register read (reads are serialised; a late reply to a timed-out read is
// dropped because every read first clears the slot). Identification at open: the version
// register (0x2E) must answer within reply_ms; then RSW, RRATE, BAUD (0x02–0x04), ACCRANGE
// (0x21) and the accel offset registers (0x05–0x07) are read. Unless rate=keep, RRATE is
// raised to highest_rate_code() of RSW and BAUD (unlock, RRATE, save, restart: the device
// applies a rate only after a restart) and read back; a model that keeps a lower rate keeps
// it (warnings() says so). Samples are raw counts, de-calibrated as
// raw = output + offset·unit (the device outputs measured − offset), so the sample domain
// never moves when the registers do. The register unit is the option offset_lsb_counts, or
// measured on the device: at open when the registers already hold offsets (else the
// samples would be in the device's offset domain), otherwise at the first write. The
// measurement sets AXOFFSET to base ± kUnitStep for kUnitSamples packets each and restores
// it; if it fails with offsets held, the device streams its output and refuses writes
// (warnings() says why). Every register write follows an unlock and is checked by a read
// back, re-sent when a write was lost (the device never ACKs).
// write_calibration: the registers before it are kept, the bias becomes the three offset
// registers (unlock, writes, save, read back), and the effect is checked on the output:
// each axis must move by −Δregister·unit (kEffectTolerance); otherwise the old registers are
// written back and the write fails ("readback: …"). revert_calibration puts back exactly the
// registers held before the last write (also 0 when they were 0). A session writes while it
// streams: no sample reaches the ring from the first register write until the check ends.
#include "witmotion/witmotion_device.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <limits>
#include <mutex>
#include <optional>
#include <thread>
#include <vector>

#include "calib/drivers/streaming_device.hpp"
#include "witmotion/packets.hpp"

namespace calib::drivers::witmotion {
namespace {

using Offsets = std::array<std::int16_t, 3>;
using Means = std::array<double, 3>;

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
    auto config = read_registers(kRegRsw);  // RSW, RRATE, BAUD, AXOFFSET
    if (!config) return fail(config.error().code, name() + ": read RRATE: " + config.error().message);
    std::uint16_t rate_code_now = (*config)[1];
    if (auto best = highest_rate_code((*config)[0], (*config)[2]);
        options_.max_rate && best &&
        rate_hz(*best).value_or(0) > rate_hz(static_cast<std::uint8_t>(rate_code_now)).value_or(0)) {
      auto raised = raise_rate(*best);
      if (!raised) return std::unexpected(raised.error());
      if (*raised != *best) {
        rate_note_ = "RRATE " + std::to_string(*best) +
                     " (the highest the baud carries) was written, the device kept " + std::to_string(*raised);
      }
      rate_code_now = *raised;
    }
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
    if (auto hz = rate_hz(static_cast<std::uint8_t>(rate_code_now))) {
      caps_.rate_hz = static_cast<std::uint32_t>(*hz);
      caps_.rates_hz = {caps_.rate_hz};
    }
    set_offsets(*offsets);
    // Offsets already held: the unit is needed now, or the samples would be the device's
    // output (raw − offsets·unit), a domain that moves with every write.
    if (!(lsb_counts() > 0.0) && *offsets != Offsets{}) {
      Hold hold{holding_};
      auto unit = measure_unit();
      if (!unit) {
        unit_problem_ = "offset registers hold " + offsets_text(*offsets) +
                        " but their unit could not be measured at open (" + unit.error().message +
                        "): samples are the device's offset output and writes are refused; set offset_lsb_counts";
        return {};
      }
      std::lock_guard lock(mutex_);
      lsb_counts_ = *unit;
    }
    return {};
  }

  std::vector<std::string> warnings() const override {
    auto w = StreamingDevice::warnings();
    if (!unit_problem_.empty()) w.push_back(unit_problem_);
    if (!rate_note_.empty()) w.push_back(rate_note_);
    return w;
  }

  Result<CalibrationState> read_calibration() override {
    auto offsets = read_offsets();
    if (!offsets) return std::unexpected(offsets.error());
    set_offsets(*offsets);
    return calibration_from_offsets(*offsets, lsb_counts(), caps_.counts_per_g);
  }

  StoragePlan plan_storage(const Calibration& wanted) const override { return plan_offsets_only(wanted); }

  Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) override {
    (void)generation;  // the device keeps none
    if (!unit_problem_.empty()) return fail(ErrorCode::kState, "stage: " + unit_problem_);
    Hold hold{holding_};
    auto before = read_offsets();
    if (!before) return fail(before.error().code, "read: " + before.error().message);
    set_offsets(*before);
    double unit = lsb_counts();
    if (!(unit > 0.0)) {
      auto measured = measure_unit();
      if (!measured) return fail(measured.error().code, "stage: measure the offset unit: " + measured.error().message);
      unit = *measured;
      std::lock_guard lock(mutex_);
      lsb_counts_ = unit;
    }
    Offsets regs{};
    for (std::size_t i = 0; i < 3; ++i) {
      auto r = offset_register_for(value.bias[i], unit);
      if (!r) return fail(r.error().code, "record: axis " + std::to_string(i) + ": " + r.error().message);
      regs[i] = *r;
    }
    auto output_before = mean_output();
    if (!output_before) return fail(output_before.error().code, "stage: " + output_before.error().message);
    if (auto w = write_offsets(regs, true); !w) {
      return fail(w.error().code, "readback: " + w.error().message + restore_old(*before));
    }
    auto output_after = mean_output();
    if (!output_after) {
      return fail(output_after.error().code, "readback: " + output_after.error().message + restore_old(*before));
    }
    if (auto bad = effect_error(*before, regs, unit, *output_before, *output_after)) {
      return fail(ErrorCode::kVerifyFailed, "readback: " + *bad + restore_old(*before));
    }
    {
      std::lock_guard lock(mutex_);
      before_write_ = *before;
    }
    return calibration_from_offsets(regs, unit, caps_.counts_per_g);
  }

  Result<CalibrationState> revert_calibration(std::uint32_t generation) override {
    (void)generation;
    std::optional<Offsets> old;
    {
      std::lock_guard lock(mutex_);
      old = before_write_;
    }
    if (!old) return fail(ErrorCode::kUnsupported, "revert: nothing written since the device was opened");
    Hold hold{holding_};
    if (auto w = write_offsets(*old, true); !w) return fail(w.error().code, "revert: " + w.error().message);
    {
      std::lock_guard lock(mutex_);
      before_write_.reset();
    }
    return calibration_from_offsets(*old, lsb_counts(), caps_.counts_per_g);
  }

 private:
  // The unit's error becomes a bias error of old offset × error in every de-calibrated
  // sample, outside the fit's 1σ: a wide step and 16 packets keep it well below that 1σ
  // (±400 LSB and 8 packets gave 1.2 counts on X with offset 300, 4.7σ of the fit).
  static constexpr std::int16_t kUnitStep = 1600;    // register LSB moved each way (±1.6 g at 2.048 counts/LSB)
  static constexpr std::uint64_t kUnitSamples = 16;  // packets averaged per step
  static constexpr int kSettleMs = 150;              // packets in flight after a write are skipped
  static constexpr int kWriteAttempts = 3;           // a write lost on the wire is re-sent
  static constexpr int kRestartMs = 5000;            // a restarted device answers again within this
  // The output must move by −Δregister·unit on each axis within this share (or kEffectFloor
  // counts, the noise and motion of a held device).
  static constexpr double kEffectTolerance = 0.2;
  static constexpr double kEffectFloor = 20.0;

  // No sample reaches the ring while the registers move.
  struct Hold {
    std::atomic<bool>& flag;
    explicit Hold(std::atomic<bool>& f) : flag(f) { flag = true; }
    ~Hold() { flag = false; }
    Hold(const Hold&) = delete;
    Hold& operator=(const Hold&) = delete;
  };

  // Unlock, RRATE, save, restart; then RRATE as read back once the device answers again.
  Result<std::uint16_t> raise_rate(std::uint8_t code) {
    std::vector<std::uint8_t> seq;
    for (const auto& c : {unlock(), write_register(kRegRrate, code), save(), restart()}) {
      seq.insert(seq.end(), c.begin(), c.end());
    }
    if (auto w = transport().write(seq, options_.reply_ms); !w) return std::unexpected(w.error());
    Result<std::array<std::uint16_t, 4>> back = fail(ErrorCode::kTimeout, "no reply");
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(kRestartMs);
    while (!(back = read_registers(kRegRrate)) && !gone() && std::chrono::steady_clock::now() < end) {
    }
    if (!back)
      return fail(back.error().code,
                  name() + ": after the restart for RRATE " + std::to_string(code) + ": " + back.error().message);
    return (*back)[0];
  }

  double lsb_counts() {
    std::lock_guard lock(mutex_);
    return lsb_counts_;
  }
  void set_offsets(const Offsets& o) {
    std::lock_guard lock(mutex_);
    offsets_ = o;
  }

  static std::string offsets_text(const Offsets& o) {
    return std::to_string(o[0]) + " " + std::to_string(o[1]) + " " + std::to_string(o[2]);
  }

  // Writes the old registers back after a failed write; the suffix says how that went.
  // A device that reset behind its USB-UART bridge is deaf for a while: a timeout is tried
  // again for as long as a restart may take.
  std::string restore_old(const Offsets& old) {
    const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(kRestartMs);
    Result<void> w = write_offsets(old, true);
    while (!w && w.error().code == ErrorCode::kTimeout && !gone() && std::chrono::steady_clock::now() < end) {
      w = write_offsets(old, true);
    }
    if (!w) {
      return "; putting back the previous registers " + offsets_text(old) + " failed: " + w.error().message;
    }
    return "; the previous registers " + offsets_text(old) + " are back";
  }

  // The moved output against −Δregister·unit, per axis; a text when an axis is off.
  static std::optional<std::string> effect_error(const Offsets& before, const Offsets& after, double unit,
                                                 const Means& out_before, const Means& out_after) {
    for (std::size_t i = 0; i < 3; ++i) {
      const double want = -(after[i] - before[i]) * unit;
      const double got = out_after[i] - out_before[i];
      if (std::abs(got - want) > std::max(kEffectFloor, kEffectTolerance * std::abs(want))) {
        char buf[200];
        std::snprintf(buf, sizeof buf,
                      "axis %zu: the output moved by %.1f counts, the registers (%d → %d at %.4f counts/LSB) "
                      "should move it by %.1f",
                      i, got, before[i], after[i], unit, want);
        return std::string(buf);
      }
    }
    return std::nullopt;
  }

  // Mean X output with AXOFFSET at base ± kUnitStep, then base again.
  Result<double> measure_unit() {
    Offsets base{};
    {
      std::lock_guard lock(mutex_);
      base = offsets_;
    }
    // Within the register's range: the step shrinks on the side of a limit.
    const std::array<std::int16_t, 2> at = {
        static_cast<std::int16_t>(std::min<int>(base[0] + kUnitStep, std::numeric_limits<std::int16_t>::max())),
        static_cast<std::int16_t>(std::max<int>(base[0] - kUnitStep, std::numeric_limits<std::int16_t>::min()))};
    std::array<double, 2> x{};
    for (std::size_t k = 0; k < 2; ++k) {
      Offsets moved = base;
      moved[0] = at[k];
      auto w = write_offsets(moved, false);
      auto m = w ? mean_output() : Result<Means>(std::unexpected(w.error()));
      if (!m) {
        (void)write_offsets(base, false);
        return std::unexpected(m.error());
      }
      x[k] = (*m)[0];
    }
    if (auto w = write_offsets(base, false); !w) return std::unexpected(w.error());
    return offset_counts_per_lsb(at[0] - at[1], x[0] - x[1]);
  }

  // Unlock, the three offset registers (and save when `persist`), then a read back; re-sent
  // while the read back differs (a write the device never got).
  Result<void> write_offsets(const Offsets& regs, bool persist) {
    std::vector<std::uint8_t> seq = offset_write_sequence(regs);
    if (!persist) seq.resize(seq.size() - save().size());
    Offsets seen{};
    for (int attempt = 0; attempt < kWriteAttempts; ++attempt) {
      if (auto w = transport().write(seq, options_.reply_ms); !w) return w;
      auto back = read_offsets();
      if (!back) return std::unexpected(back.error());
      set_offsets(*back);
      if (*back == regs) return {};
      seen = *back;
    }
    return fail(ErrorCode::kVerifyFailed, "the offset registers read back " + offsets_text(seen) + " after " +
                                              std::to_string(kWriteAttempts) + " writes of " + offsets_text(regs) +
                                              " (writes lost: no unlock, or a locked device)");
  }

  // Mean output of kUnitSamples accel packets, after kSettleMs for those in flight.
  Result<Means> mean_output() {
    std::this_thread::sleep_for(std::chrono::milliseconds(kSettleMs));
    std::unique_lock lock(mutex_);
    sum_ = {};
    n_ = 0;
    const int wait_ms =
        3000 + static_cast<int>(kUnitSamples) * 1000 / std::max<int>(1, static_cast<int>(caps_.rate_hz));
    if (!reply_cv_.wait_for(lock, std::chrono::milliseconds(wait_ms),
                            [this] { return n_ >= kUnitSamples || gone(); }) ||
        gone()) {
      return fail(ErrorCode::kTimeout, "no accel packets while measuring the output");
    }
    Means m{};
    for (std::size_t i = 0; i < 3; ++i) m[i] = sum_[i] / static_cast<double>(n_);
    return m;
  }

  Result<Offsets> read_offsets() {
    auto r = read_registers(kRegAxOffset);
    if (!r) return fail(r.error().code, name() + ": read offsets: " + r.error().message);
    return Offsets{static_cast<std::int16_t>((*r)[0]), static_cast<std::int16_t>((*r)[1]),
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
    Offsets offsets{};
    double unit = 0.0;
    {
      std::lock_guard lock(mutex_);
      offsets = offsets_;
      unit = lsb_counts_;
      for (std::size_t i = 0; i < 3; ++i) sum_[i] += (*counts)[i];
      if (++n_ == kUnitSamples) reply_cv_.notify_all();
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
  std::mutex mutex_;          // guards reply_, offsets_, lsb_counts_, before_write_, sum_, n_
  std::condition_variable reply_cv_;
  std::optional<std::array<std::uint16_t, 4>> reply_;
  Offsets offsets_{};                    // the registers as last read back
  double lsb_counts_ = 0.0;              // counts per offset LSB: the option, or measured
  std::optional<Offsets> before_write_;  // the registers before the last write (revert)
  Means sum_{};                          // output since the last reset (mean_output)
  std::uint64_t n_ = 0;
  std::atomic<bool> holding_{false};  // registers move: samples are not pushed
  std::string unit_problem_;          // set at open, read-only afterwards
  std::string rate_note_;             // set at open, read-only afterwards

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
