// SPDX-License-Identifier: MIT
// The x-IMU3 device class. Problem: the device sends factory-calibrated accel (g) in binary
// or ASCII data messages interleaved with JSON command echoes, has no sample counter, and a
// reply may belong to an earlier, timed-out command. The reader thread splits messages
// (MessageSplitter: LF-terminated, byte-stuffed binary), routes command messages to the one
// outstanding command (matched by its byte-exact key, match_response(); others dropped) and
// turns each Inertial message into a raw sample: u = uncalibrate(i_c) with the settings the
// device applies, counts = u·counts_per_g. Settings written take effect at the "apply" echo,
// so the reader switches to them at that point of the stream (the divisor too). The sequence
// number counts sample periods (400 Hz / inertial divisor) from the device timestamp, so
// messages lost on the way show as sequence gaps. Malformed messages are counted as rejected.
// Identification at open: ping (serial number), the three calibration keys, the divisor.
//
// set_rate: {"inertial_message_rate_divisor":400/rate} (echo checked), then {"apply":null}.
// write_calibration (only with the factory opt-in): the previous settings are read first (the
// archive to restore), then factory → the three keys (each echo compared in the device's
// number format) → save → apply → read back and compare. On any failure the previous values
// are written back (saved again when the new ones were saved) and the error says so.
// Calibrated output (factory opt-in only, for the verification pose): the device's own
// output as it is, in µm/s².
#include "x_imu3/ximu3_device.hpp"

#include <array>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>

#include "calib/drivers/streaming_device.hpp"
#include "calib/drivers/units.hpp"
#include "x_imu3/data_messages.hpp"
#include "x_imu3/framing.hpp"
#include "x_imu3/probe.hpp"

namespace calib::drivers::ximu3 {
namespace {

constexpr std::array<std::string_view, 3> kCalibrationKeys = {kKeyMisalignment, kKeySensitivity, kKeyOffset};

// The rates the divisor can give exactly: 400 Hz / n for the n that divide 400.
std::vector<std::uint32_t> divisor_rates() {
  std::vector<std::uint32_t> rates;
  for (std::uint32_t n = 1; n <= 400; ++n) {
    if (400 % n == 0) rates.push_back(400 / n);
  }
  return rates;
}

std::string divisor_rates_text(const std::vector<std::uint32_t>& rates) {
  std::string s;
  for (auto r : rates) s += (s.empty() ? "" : ", ") + std::to_string(r);
  return s;
}

class XImu3Device final : public StreamingDevice {
 public:
  XImu3Device(std::unique_ptr<Transport> transport, XImu3Options options)
      : StreamingDevice(std::move(transport), "x-imu3"), options_(options) {}
  ~XImu3Device() override { stop_reader(); }

  Result<void> start() {
    if (auto r = start_reader(); !r) return r;
    auto ping = command("ping");
    if (!ping) return fail(ping.error().code, name() + ": ping: " + ping.error().message);
    auto id = parse_ping(CommandResponse{"ping", *ping, std::nullopt});
    if (!id) return fail(id.error().code, name() + ": ping: " + id.error().message);
    auto divisor = command(kKeyRateDivisor);
    if (!divisor || !divisor->is_number_integer() || divisor->get<int>() < 1) {
      return fail(ErrorCode::kProtocol, name() + ": read inertial_message_rate_divisor: " +
                                            (divisor ? "not a positive integer" : divisor.error().message));
    }
    auto cal = read_settings();
    if (!cal) return fail(cal.error().code, name() + ": " + cal.error().message);
    auto fw = command("firmware_version");
    set_identity(Identity{"x-imu3", "x-io Technologies", id->name, id->serial,
                          fw && fw->is_string() ? fw->get<std::string>() : ""});
    caps_.gyro = true;
    caps_.range_g = 16;
    caps_.counts_per_g = options_.counts_per_g;
    caps_.rate_hz = static_cast<std::uint32_t>(std::lround(kBaseRateHz / divisor->get<int>()));
    caps_.rates_hz = divisor_rates();
    caps_.flash_calibration = options_.factory;
    caps_.calibrated_output = options_.factory;
    std::lock_guard lock(mutex_);
    applied_ = Held{*cal, divisor->get<int>()};
    held_ = applied_;
    return {};
  }

  std::vector<std::string> warnings() const override {
    auto w = StreamingDevice::warnings();
    if (!options_.factory) {
      w.push_back(
          "x-imu3: calibd writes nothing to this device; writing its calibration needs factory mode, which x-io "
          "reserves for customer support: opt in with factory=1 in the device spec (docs/devices/x-imu3.md)");
    }
    return w;
  }

  Result<void> set_rate(std::uint32_t rate_hz) override {
    if (rate_hz == 0 || 400 % rate_hz != 0) {
      return fail(ErrorCode::kInvalidArgument, name() + ": " + std::to_string(rate_hz) +
                                                   " Hz is not 400 Hz divided by a whole number (" +
                                                   divisor_rates_text(divisor_rates()) + " Hz)");
    }
    const int divisor = static_cast<int>(400 / rate_hz);
    auto echo = command(kKeyRateDivisor, divisor);
    if (!echo) return fail(echo.error().code, name() + ": set inertial_message_rate_divisor: " + echo.error().message);
    if (!echo->is_number_integer() || echo->get<int>() != divisor) {
      return fail(ErrorCode::kNak, name() + ": the device kept inertial_message_rate_divisor " + echo->dump() +
                                       " instead of " + std::to_string(divisor));
    }
    {
      std::lock_guard lock(mutex_);
      held_.divisor = divisor;
    }
    if (auto a = command("apply"); !a) return fail(a.error().code, name() + ": apply: " + a.error().message);
    set_declared_rate(rate_hz);
    return {};
  }

  Result<void> set_output_mode(OutputMode mode) override {
    if (mode == OutputMode::kCalibrated && !options_.factory) return StreamingDevice::set_output_mode(mode);
    calibrated_output_.store(mode == OutputMode::kCalibrated);
    return {};
  }

  Result<CalibrationState> read_calibration() override {
    auto cal = read_settings();
    if (!cal) return fail(cal.error().code, name() + ": " + cal.error().message);
    return state_of(*cal);
  }

  StoragePlan plan_storage(const Calibration& wanted) const override { return plan_settings(wanted); }

  Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) override {
    if (!options_.factory) return StreamingDevice::write_calibration(value, generation);
    auto wanted = settings_from_calibration(value, options_.counts_per_g);
    if (!wanted) return fail(wanted.error().code, "record: " + wanted.error().message);
    auto before = read_settings();  // what a failure restores
    if (!before) return fail(before.error().code, "stage: the current settings: " + before.error().message);
    if (auto f = command("factory"); !f) return fail(f.error().code, "stage: factory: " + f.error().message);
    if (auto r = put_settings(*wanted); !r) return restore_after("stage: ", r.error(), *before, false);
    if (auto s = command("save"); !s) return restore_after("commit: save: ", s.error(), *before, true);
    if (auto a = command("apply"); !a) return restore_after("commit: apply: ", a.error(), *before, true);
    auto back = read_settings();
    if (!back) return restore_after("confirm: ", back.error(), *before, true);
    if (!same_settings(*back, *wanted)) {
      return restore_after(
          "confirm: ", Error{ErrorCode::kVerifyFailed, "the settings read back differ from those written"}, *before,
          true);
    }
    return state_of(*back);
  }

 private:
  struct Held {
    AccelCalibration cal;
    int divisor = 8;
  };

  CalibrationState state_of(const AccelCalibration& cal) const {
    CalibrationState st;
    st.has_calibration = true;
    st.value = calibration_from_settings(cal, options_.counts_per_g);
    st.location = "device settings accelerometer_misalignment/sensitivity/offset";
    return st;
  }

  Result<AccelCalibration> read_settings() {
    AccelCalibration cal;
    for (std::string_view key : kCalibrationKeys) {
      auto v = command(key);
      if (!v) return fail(v.error().code, "read " + std::string(key) + ": " + v.error().message);
      if (auto r = apply_calibration_response(CommandResponse{std::string(key), *v, std::nullopt}, cal); !r) {
        return fail(r.error().code, "read " + std::string(key) + ": " + r.error().message);
      }
    }
    return cal;
  }

  // The three keys, each echo compared with what was sent (the device echoes what it stored).
  Result<void> put_settings(const AccelCalibration& cal) {
    for (std::string_view key : kCalibrationKeys) {
      const nlohmann::json value = calibration_setting(cal, key);
      auto echo = command(key, value);
      if (!echo) return fail(echo.error().code, std::string(key) + ": " + echo.error().message);
      AccelCalibration stored = cal;
      if (auto r = apply_calibration_response(CommandResponse{std::string(key), *echo, std::nullopt}, stored); !r) {
        return fail(r.error().code, std::string(key) + ": echo: " + r.error().message);
      }
      if (!same_settings(stored, cal)) {
        return fail(ErrorCode::kNak, std::string(key) + ": the device stored " + echo->dump() + " instead of " +
                                         value.dump() + " (write refused)");
      }
      std::lock_guard lock(mutex_);
      held_.cal = stored;
    }
    return {};
  }

  // A failed write: the previous settings back (saved again when the new ones may be saved),
  // applied at once and read back. The error keeps the failing step first.
  Result<CalibrationState> restore_after(const std::string& step, const Error& why, const AccelCalibration& before,
                                         bool saved) {
    if (gone()) {  // unplugged or reset: nothing can be sent; what it restarts with depends on the save
      return fail(why.code, step + why.message +
                                (saved ? "; the device was lost after the save was sent: it may restart with the new "
                                         "settings (check them with calibctl device-info when it is back)"
                                       : "; the device was lost before the new settings were saved: it restarts "
                                         "with its previous (saved) settings"));
    }
    auto restored = [&]() -> Result<void> {
      if (auto r = put_settings(before); !r) return r;
      if (saved) {
        if (auto s = command("save"); !s) return fail(s.error().code, "save: " + s.error().message);
      }
      if (auto a = command("apply"); !a) return fail(a.error().code, "apply: " + a.error().message);
      auto back = read_settings();
      if (!back) return std::unexpected(back.error());
      if (!same_settings(*back, before)) return fail(ErrorCode::kVerifyFailed, "the settings read back differ");
      return {};
    }();
    if (restored) return fail(why.code, step + why.message + "; the previous settings were restored");
    return fail(why.code, step + why.message + "; restoring the previous settings failed (" + restored.error().message +
                              "): the device may apply the new values" +
                              (saved ? ", saved in its EEPROM" : " until it is reset (they were not saved)"));
  }

  // Sends {"key":value}\n (re-sent once) and returns the echoed value.
  Result<nlohmann::json> command(std::string_view key, const nlohmann::json& value = nullptr) {
    std::lock_guard serial(request_mutex_);
    std::unique_lock lock(mutex_);
    pending_key_ = std::string(key);
    reply_.reset();
    const auto bytes = encode_command(key, value);
    for (int attempt = 0; attempt < 2 && !reply_; ++attempt) {
      lock.unlock();
      auto w = transport().write(bytes, options_.reply_ms);
      lock.lock();
      if (!w) {
        pending_key_.clear();
        return std::unexpected(w.error());
      }
      reply_cv_.wait_for(lock, std::chrono::milliseconds(options_.reply_ms / 2),
                         [this] { return reply_.has_value() || gone(); });
      if (gone()) {
        pending_key_.clear();
        return std::unexpected(gone_error());
      }
    }
    pending_key_.clear();
    if (!reply_) return fail(ErrorCode::kTimeout, "no echo within " + std::to_string(options_.reply_ms) + " ms");
    return std::move(*reply_);
  }

  void on_gone(const Error&) override {
    std::lock_guard lock(mutex_);
    reply_cv_.notify_all();
  }

  void on_bytes(std::span<const std::uint8_t> bytes) override {
    splitter_.feed(bytes, [this](std::span<const std::uint8_t> m) { on_message(m); });
  }

  void on_message(std::span<const std::uint8_t> m) {
    const MessageKind kind = message_kind(m);
    if (kind == MessageKind::kCommand) {
      auto r = parse_response(m);
      if (!r) return add_rejected(1);
      std::lock_guard lock(mutex_);
      if (pending_key_.empty() || reply_) return;
      auto v = match_response(*r, pending_key_);
      if (!v && v.error().code != ErrorCode::kNak) return;  // another command's reply
      if (v && pending_key_ == "apply") applied_ = held_;   // from the next message on
      reply_ = std::move(v);
      reply_cv_.notify_all();
      return;
    }
    if (kind != MessageKind::kAscii && kind != MessageKind::kBinary) return add_rejected(1);
    auto d = parse_data(m);
    if (!d) return add_rejected(1);
    if (d->id != kInertial || !streaming()) return;
    auto in = to_inertial(*d);
    if (!in) return add_rejected(1);
    Held now;
    {
      std::lock_guard lock(mutex_);
      now = applied_;
    }
    Sample s;
    s.seq = next_seq(in->timestamp_us, now.divisor);
    s.t_us = in->timestamp_us;
    if (calibrated_output_.load()) {
      for (std::size_t i = 0; i < 3; ++i) {
        s.accel[i] = static_cast<std::int32_t>(std::lround(in->accel_g[i] * kStandardGravityMps2 * 1e6));
      }
      s.flags = kSampleCalibrated;
    } else {
      auto u = uncalibrate(in->accel_g, now.cal);
      if (!u) return add_rejected(1);
      for (std::size_t i = 0; i < 3; ++i)
        s.accel[i] = static_cast<std::int32_t>(std::lround((*u)[i] * options_.counts_per_g));
    }
    for (std::size_t i = 0; i < 3; ++i) {
      s.gyro[i] = static_cast<std::int32_t>(std::lround(in->gyro_dps[i] * 1000.0));  // mdps
    }
    s.flags |= kSampleHasGyro;
    push_sample(s);
  }

  // Sample periods since the previous message (at least one), so a new divisor continues the count.
  std::uint32_t next_seq(std::uint64_t t_us, int divisor) {
    const double period_us = 1e6 * divisor / kBaseRateHz;
    if (!last_t_us_) {
      last_seq_ = static_cast<std::uint32_t>(std::llround(static_cast<double>(t_us) / period_us));
    } else {
      const double dt = static_cast<double>(t_us) - static_cast<double>(*last_t_us_);
      last_seq_ += static_cast<std::uint32_t>(std::max<long long>(1, std::llround(dt / period_us)));
    }
    last_t_us_ = t_us;
    return last_seq_;
  }

  XImu3Options options_;
  std::mutex request_mutex_;  // one command at a time
  std::mutex mutex_;          // guards pending_key_, reply_, applied_, held_
  std::condition_variable reply_cv_;
  std::string pending_key_;
  std::optional<Result<nlohmann::json>> reply_;  // the echoed value or the device's refusal (kNak)
  Held applied_;                                 // what the device applies (decodes the stream)
  Held held_;                                    // as written, applied at the next "apply" echo
  std::atomic<bool> calibrated_output_{false};

  // Reader thread only.
  MessageSplitter splitter_;
  std::optional<std::uint64_t> last_t_us_;
  std::uint32_t last_seq_ = 0;
};

}  // namespace

Result<std::unique_ptr<Device>> open_ximu3_device(std::unique_ptr<Transport> transport, XImu3Options options) {
  if (!transport) return fail(ErrorCode::kInvalidArgument, "x-imu3: no transport");
  if (!(options.counts_per_g > 0.0)) return fail(ErrorCode::kInvalidArgument, "x-imu3: counts_per_g must be > 0");
  auto dev = std::make_unique<XImu3Device>(std::move(transport), options);
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace calib::drivers::ximu3
