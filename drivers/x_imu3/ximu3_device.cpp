// SPDX-License-Identifier: MIT
// The x-IMU3 device class. Problem: the device sends factory-calibrated accel (g) in binary
// or ASCII data messages interleaved with JSON command echoes, has no sample counter, and a
// reply may belong to an earlier, timed-out command. The reader thread splits messages
// (MessageSplitter: LF-terminated, byte-stuffed binary), routes command messages to the one
// outstanding command (matched by its byte-exact key, match_response(); others dropped) and
// turns each Inertial message into a raw sample: u = uncalibrate(i_c) with the device's own
// settings (read at open and by read_calibration), counts = u·counts_per_g. The sequence
// number is the device timestamp in sample periods (400 Hz / inertial divisor), so messages
// lost on the way show as sequence gaps. Malformed messages are counted as rejected.
// Identification at open: ping (serial number), the three calibration keys, the divisor.
#include "x_imu3/ximu3_device.hpp"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <mutex>
#include <optional>

#include "calib/drivers/streaming_device.hpp"
#include "x_imu3/data_messages.hpp"
#include "x_imu3/framing.hpp"
#include "x_imu3/probe.hpp"

namespace calib::drivers::ximu3 {
namespace {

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
    auto divisor = command("inertial_message_rate_divisor");
    if (!divisor || !divisor->is_number_integer() || divisor->get<int>() < 1) {
      return fail(ErrorCode::kProtocol, name() + ": read inertial_message_rate_divisor: " +
                                            (divisor ? "not a positive integer" : divisor.error().message));
    }
    auto cal = read_settings();
    if (!cal) return std::unexpected(cal.error());
    auto fw = command("firmware_version");
    set_identity(Identity{"x-imu3", "x-io Technologies", id->name, id->serial,
                          fw && fw->is_string() ? fw->get<std::string>() : ""});
    caps_.gyro = true;
    caps_.range_g = 16;
    caps_.counts_per_g = options_.counts_per_g;
    caps_.rate_hz = static_cast<std::uint32_t>(std::lround(kBaseRateHz / divisor->get<int>()));
    caps_.rates_hz = {caps_.rate_hz};
    std::lock_guard lock(mutex_);
    cal_ = *cal;
    divisor_ = divisor->get<int>();
    return {};
  }

  Result<CalibrationState> read_calibration() override {
    auto cal = read_settings();
    if (!cal) return std::unexpected(cal.error());
    {
      std::lock_guard lock(mutex_);
      cal_ = *cal;
    }
    CalibrationState st;
    st.has_calibration = true;
    st.value = calibration_from_settings(*cal, options_.counts_per_g);
    st.location = "device settings accelerometer_misalignment/sensitivity/offset";
    return st;
  }

  StoragePlan plan_storage(const Calibration& wanted) const override { return plan_settings(wanted); }

 private:
  Result<AccelCalibration> read_settings() {
    AccelCalibration cal;
    for (std::string_view key : {kKeyMisalignment, kKeySensitivity, kKeyOffset}) {
      auto v = command(key);
      if (!v) return fail(v.error().code, name() + ": read " + std::string(key) + ": " + v.error().message);
      if (auto r = apply_calibration_response(CommandResponse{std::string(key), *v, std::nullopt}, cal); !r) {
        return fail(r.error().code, name() + ": read " + std::string(key) + ": " + r.error().message);
      }
    }
    return cal;
  }

  // Sends {"key":null} (re-sent once) and returns the echoed value.
  Result<nlohmann::json> command(std::string_view key) {
    std::lock_guard serial(request_mutex_);
    std::unique_lock lock(mutex_);
    pending_key_ = std::string(key);
    reply_.reset();
    const auto bytes = encode_command(key);
    for (int attempt = 0; attempt < 2 && !reply_; ++attempt) {
      lock.unlock();
      auto w = transport().write(bytes, options_.reply_ms);
      lock.lock();
      if (!w) return std::unexpected(w.error());
      reply_cv_.wait_for(lock, std::chrono::milliseconds(options_.reply_ms / 2),
                         [this] { return reply_.has_value() || gone(); });
      if (gone()) return std::unexpected(gone_error());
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
    AccelCalibration cal;
    int divisor = 1;
    {
      std::lock_guard lock(mutex_);
      cal = cal_;
      divisor = divisor_;
    }
    auto u = uncalibrate(in->accel_g, cal);
    if (!u) return add_rejected(1);
    Sample s;
    const double period_us = 1e6 * divisor / kBaseRateHz;
    s.seq = static_cast<std::uint32_t>(std::llround(static_cast<double>(in->timestamp_us) / period_us));
    s.t_us = in->timestamp_us;
    for (std::size_t i = 0; i < 3; ++i) {
      s.accel[i] = static_cast<std::int32_t>(std::lround((*u)[i] * options_.counts_per_g));
      s.gyro[i] = static_cast<std::int32_t>(std::lround(in->gyro_dps[i] * 1000.0));  // mdps
    }
    s.flags = kSampleHasGyro;
    push_sample(s);
  }

  XImu3Options options_;
  std::mutex request_mutex_;  // one command at a time
  std::mutex mutex_;          // guards pending_key_, reply_, cal_, divisor_
  std::condition_variable reply_cv_;
  std::string pending_key_;
  std::optional<Result<nlohmann::json>> reply_;  // the echoed value or the device's refusal (kNak)
  AccelCalibration cal_;
  int divisor_ = 1;

  // Reader thread only.
  MessageSplitter splitter_;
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
