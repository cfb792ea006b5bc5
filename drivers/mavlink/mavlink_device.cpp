// SPDX-License-Identifier: MIT
// The MAVLink flight-controller device: one IMU instance of an ArduPilot or PX4 board.
// Problem: the board applies its own accel calibration to what it sends, answers requests
// asynchronously (PARAM_VALUE, COMMAND_ACK) among heartbeats and other traffic, and may lose
// a reply. The reader thread runs the FrameParser (CRC_EXTRA-checked v1/v2 frames; CRC
// failures counted as rejected, skipped bytes as discarded), keeps the latest frame of the
// kind the one outstanding request waits for (a predicate; requests are serialised and
// re-sent up to 3 times), and turns the instance's IMU message (ArduPilot: RAW_IMU /
// SCALED_IMU2 / SCALED_IMU3 in mG; PX4: HIGHRES_IMU with its id, m/s²) into a raw sample by
// inverting the board's correction on the host (uncorrect_accel with the parameters read at
// open). The sequence number is the board's timestamp in message intervals, so messages
// lost on the link show as gaps. Streaming is switched with SET_MESSAGE_INTERVAL (ACK
// checked) and off again (interval −1) when the stream stops. Parameters change only in
// write_calibration: the m6 part of the value (board_params_for) as six PARAM_SETs, each
// confirmed by its PARAM_VALUE echo (3 attempts; a refused write echoes the old value and
// fails the step), then on PX4 MAV_CMD_PREFLIGHT_STORAGE (ArduPilot persists every
// PARAM_SET), then a read back.
#include "mavlink/mavlink_device.hpp"

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/drivers/streaming_device.hpp"
#include "calib/drivers/units.hpp"
#include "mavlink/frame.hpp"
#include "mavlink/messages.hpp"

namespace calib::drivers::mavlink {
namespace {

constexpr std::uint8_t kOurSysId = 255;  // a ground station's id
constexpr std::uint8_t kOurCompId = 190;

class MavlinkDevice final : public StreamingDevice {
 public:
  MavlinkDevice(std::unique_ptr<Transport> transport, MavlinkOptions options)
      : StreamingDevice(std::move(transport), "mavlink"), options_(std::move(options)) {}
  ~MavlinkDevice() override { stop_reader(); }

  Result<void> start() {
    if (auto r = start_reader(); !r) return r;
    auto hb = wait_frame(
        [](const Frame& f) {
          if (f.msgid != kHeartbeat) return false;
          auto h = decode_heartbeat(f);
          return h && (h->autopilot == kAutopilotArduPilot || h->autopilot == kAutopilotPx4);
        },
        std::max(options_.reply_ms, 2500));
    if (!hb)
      return fail(hb.error().code, name() + ": heartbeat of an ArduPilot or PX4 autopilot: " + hb.error().message);
    sysid_ = hb->sysid;
    compid_ = hb->compid;
    autopilot_ = decode_heartbeat(*hb)->autopilot == kAutopilotPx4 ? Autopilot::kPx4 : Autopilot::kArduPilot;
    auto names = accel_param_names(autopilot_, options_.imu);
    if (!names) return fail(names.error().code, name() + ": " + names.error().message);
    names_ = *names;
    {
      std::lock_guard lock(mutex_);
      imu_msgid_ = autopilot_ == Autopilot::kPx4 ? kHighresImu
                   : options_.imu == 0           ? kRawImu
                   : options_.imu == 1           ? kScaledImu2
                                                 : kScaledImu3;
    }
    auto cal = read_board_cal();
    if (!cal) return std::unexpected(cal.error());
    auto id = read_param(names_.id);
    if (!id) return fail(id.error().code, name() + ": read " + names_.id + ": " + id.error().message);
    const std::int32_t accel_id = param_int_from_float(id->value, autopilot_);
    std::string serial = options_.serial;
    if (serial.empty()) {
      serial = std::string(autopilot_ == Autopilot::kArduPilot ? "ardupilot" : "px4") + "-" + std::to_string(sysid_) +
               "-imu" + std::to_string(options_.imu) + "-" + std::to_string(accel_id);
    }
    set_identity(Identity{"mavlink", autopilot_ == Autopilot::kArduPilot ? "ArduPilot" : "PX4",
                          "flight controller IMU " + std::to_string(options_.imu), serial, ""});
    caps_.gyro = true;
    caps_.flash_calibration = true;  // offsets and scales (plan_storage says what stays host-side)
    caps_.counts_per_g = options_.counts_per_g;
    caps_.rate_hz = options_.rate_hz;
    caps_.rates_hz = {options_.rate_hz};
    std::lock_guard lock(mutex_);
    cal_ = *cal;
    return {};
  }

  Result<CalibrationState> read_calibration() override {
    auto cal = read_board_cal();
    if (!cal) return std::unexpected(cal.error());
    {
      std::lock_guard lock(mutex_);
      cal_ = *cal;
    }
    CalibrationState st;
    st.has_calibration = true;
    st.value = calibration_from_board(*cal, options_.counts_per_g);
    st.location = "parameters " + names_.offset[0] + ".. / " + names_.scale[0] + "..";
    return st;
  }

  StoragePlan plan_storage(const Calibration& wanted) const override { return plan_board(wanted); }

  Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) override {
    (void)generation;  // the board keeps none; the daemon's store keeps the history
    auto board = board_params_for(value, options_.counts_per_g);
    if (!board) return fail(board.error().code, "record: " + board.error().message);
    auto old = read_board_cal();  // what a failed write sets back
    if (!old) return fail(old.error().code, "read: " + old.error().message);
    std::vector<ParamWrite> writes;
    for (std::size_t i = 0; i < 3; ++i) {
      writes.push_back(
          {names_.offset[i], static_cast<float>(board->offset_mps2[i]), static_cast<float>(old->offset_mps2[i])});
      writes.push_back({names_.scale[i], static_cast<float>(board->scale[i]), static_cast<float>(old->scale[i])});
    }
    for (std::size_t i = 0; i < writes.size(); ++i) {
      if (auto r = set_param(writes[i].id, writes[i].value); !r) {
        return std::unexpected(undo_partial_write(std::span(writes).first(i + 1), r.error()));
      }
    }
    if (autopilot_ == Autopilot::kPx4) {
      CommandLong c;
      c.target_system = sysid_;
      c.target_component = compid_;
      c.command = kCmdPreflightStorage;
      c.param[0] = 1.0f;  // write parameters to storage
      auto ack = request(kCommandLong, encode(c), [](const Frame& f) {
        if (f.msgid != kCommandAck) return false;
        auto a = decode_command_ack(f);
        return a && a->command == kCmdPreflightStorage;
      });
      if (!ack) return fail(ack.error().code, "commit: PREFLIGHT_STORAGE: " + ack.error().message);
      if (const auto a = decode_command_ack(*ack); a->result != kResultAccepted) {
        return fail(ErrorCode::kNak, "commit: PREFLIGHT_STORAGE result " + std::to_string(a->result));
      }
    }
    auto back = read_calibration();
    if (!back) return fail(back.error().code, "readback: " + back.error().message);
    return back;
  }

 private:
  struct ParamWrite {
    std::string id;
    float value = 0.0f;
    float old_value = 0.0f;
  };

  // A failed write leaves the parameters set so far (the failed one perhaps too: a lost echo)
  // on the board, which persists each PARAM_SET (ArduPilot at once, PX4 by autosave): set
  // them back and read the board. Its old values there: the write failed cleanly (`failure`,
  // a "stage:" error). Otherwise some new values may be active: a "confirm:" error, so the
  // flow restores the previous calibration, or records a restore pending while the board is
  // gone (a reboot) and restores it when it is back.
  Error undo_partial_write(std::span<const ParamWrite> sent, const Error& failure) {
    std::string left;
    for (const auto& w : sent) {
      (void)set_param(w.id, w.old_value);
      auto now = read_param(w.id);
      if (!now) {
        left += (left.empty() ? "" : ", ") + w.id + " unreadable (" + now.error().message + ")";
      } else if (now->value != w.old_value) {
        left += (left.empty() ? "" : ", ") + w.id + " = " + std::to_string(now->value);
      }
    }
    if (left.empty()) {
      return Error{failure.code, failure.message + "; the board's previous parameters are set again"};
    }
    const std::string what = failure.message.starts_with("stage: ") ? failure.message.substr(7) : failure.message;
    return Error{failure.code, "confirm: " + what + "; the board may apply new parameters: " + left};
  }

  // PARAM_SET `id` = value; the PARAM_VALUE echo must carry the value (float32 exact).
  Result<void> set_param(const std::string& id, float value) {
    auto payload = encode(ParamSet{sysid_, compid_, id, value, kParamTypeReal32});
    if (!payload) return fail(payload.error().code, "stage: " + id + ": " + payload.error().message);
    auto f = request(kParamSet, *payload, [id](const Frame& f) {
      if (f.msgid != kParamValue) return false;
      auto v = decode_param_value(f);
      return v && v->param_id == id;
    });
    if (!f) return fail(f.error().code, "stage: " + id + ": " + f.error().message);
    const float echo = decode_param_value(*f)->value;
    if (echo != value) {
      return fail(ErrorCode::kNak, "stage: " + id + ": the board kept " + std::to_string(echo) + " instead of " +
                                       std::to_string(value) + " (write refused)");
    }
    return {};
  }

  Result<void> on_stream_start() override { return request_interval(1e6f / static_cast<float>(options_.rate_hz)); }
  Result<void> on_stream_stop() override { return request_interval(-1.0f); }

  Result<void> request_interval(float interval_us) {
    const CommandLong c = set_message_interval(sysid_, compid_, imu_msgid_, interval_us);
    auto ack = request(kCommandLong, encode(c), [](const Frame& f) {
      if (f.msgid != kCommandAck) return false;
      auto a = decode_command_ack(f);
      return a && a->command == kCmdSetMessageInterval;
    });
    if (!ack) return fail(ack.error().code, name() + ": SET_MESSAGE_INTERVAL: " + ack.error().message);
    if (const auto a = decode_command_ack(*ack); a->result != kResultAccepted) {
      return fail(ErrorCode::kNak, name() + ": SET_MESSAGE_INTERVAL: result " + std::to_string(a->result));
    }
    return {};
  }

  Result<BoardAccelCal> read_board_cal() {
    BoardAccelCal cal;
    for (std::size_t i = 0; i < 3; ++i) {
      auto off = read_param(names_.offset[i]);
      if (!off) return fail(off.error().code, name() + ": read " + names_.offset[i] + ": " + off.error().message);
      auto sc = read_param(names_.scale[i]);
      if (!sc) return fail(sc.error().code, name() + ": read " + names_.scale[i] + ": " + sc.error().message);
      cal.offset_mps2[i] = off->value;
      cal.scale[i] = sc->value;
    }
    return cal;
  }

  Result<ParamValue> read_param(const std::string& id) {
    auto payload = encode(ParamRequestRead{sysid_, compid_, id, -1});
    if (!payload) return std::unexpected(payload.error());
    auto f = request(kParamRequestRead, *payload, [id](const Frame& f) {
      if (f.msgid != kParamValue) return false;
      auto v = decode_param_value(f);
      return v && v->param_id == id;
    });
    if (!f) return std::unexpected(f.error());
    return decode_param_value(*f);
  }

  // Sends msgid/payload (up to 3 times) until a frame satisfying `match` arrives.
  Result<Frame> request(std::uint32_t msgid, const std::vector<std::uint8_t>& payload,
                        const std::function<bool(const Frame&)>& match) {
    std::lock_guard serial(request_mutex_);
    for (int attempt = 0; attempt < 3; ++attempt) {
      auto frame = encode_frame({2, tx_seq_++, kOurSysId, kOurCompId}, msgid, payload);
      if (!frame) return std::unexpected(frame.error());
      arm(match);
      if (auto w = transport().write(*frame, options_.reply_ms); !w) return std::unexpected(w.error());
      auto got = wait_armed(options_.reply_ms / 3 + 1);
      if (got || got.error().code != ErrorCode::kTimeout) return got;
    }
    return fail(ErrorCode::kTimeout,
                "no reply after 3 attempts of " + std::to_string(options_.reply_ms / 3 + 1) + " ms");
  }

  Result<Frame> wait_frame(std::function<bool(const Frame&)> match, int timeout_ms) {
    std::lock_guard serial(request_mutex_);
    arm(std::move(match));
    return wait_armed(timeout_ms);
  }

  void arm(std::function<bool(const Frame&)> match) {
    std::lock_guard lock(mutex_);
    match_ = std::move(match);
    reply_.reset();
  }

  Result<Frame> wait_armed(int timeout_ms) {
    std::unique_lock lock(mutex_);
    reply_cv_.wait_for(lock, std::chrono::milliseconds(timeout_ms), [this] { return reply_.has_value() || gone(); });
    match_ = nullptr;
    if (reply_) return std::move(*reply_);
    if (gone()) return std::unexpected(gone_error());
    return fail(ErrorCode::kTimeout, "no reply within " + std::to_string(timeout_ms) + " ms");
  }

  void on_gone(const Error&) override {
    std::lock_guard lock(mutex_);
    reply_cv_.notify_all();
  }

  void on_bytes(std::span<const std::uint8_t> bytes) override {
    parser_.feed(bytes, [this](const Frame& f) { on_frame(f); });
    set_framing_counts(parser_.stats().crc_errors, parser_.stats().bytes_discarded);
  }

  void on_frame(const Frame& f) {
    {
      std::lock_guard lock(mutex_);
      if (match_ && !reply_ && match_(f)) {
        reply_ = f;
        reply_cv_.notify_all();
      }
    }
    if (!streaming() || f.msgid != imu_msgid_ || f.sysid != sysid_) return;
    std::array<double, 3> acc{};
    std::uint64_t t_us = 0;
    if (imu_msgid_ == kHighresImu) {
      auto h = decode_highres_imu(f);
      if (!h || h->id != options_.imu) return;
      for (std::size_t i = 0; i < 3; ++i) acc[i] = h->acc_mps2[i];
      t_us = h->time_usec;
    } else if (imu_msgid_ == kRawImu) {
      auto r = decode_raw_imu(f);
      if (!r) return;
      for (std::size_t i = 0; i < 3; ++i) acc[i] = r->acc[i] * kStandardGravityMps2 / 1000.0;
      t_us = r->time_usec;
    } else {
      auto s = decode_scaled_imu(f);
      if (!s) return;
      for (std::size_t i = 0; i < 3; ++i) acc[i] = s->acc_mg[i] * kStandardGravityMps2 / 1000.0;
      t_us = static_cast<std::uint64_t>(s->time_boot_ms) * 1000U;
    }
    BoardAccelCal cal;
    {
      std::lock_guard lock(mutex_);
      cal = cal_;
    }
    auto raw = uncorrect_accel(acc, cal);
    if (!raw) return add_rejected(1);
    Sample s;
    const double interval_us = 1e6 / options_.rate_hz;
    s.seq = static_cast<std::uint32_t>(std::llround(static_cast<double>(t_us) / interval_us));
    s.t_us = t_us;
    for (std::size_t i = 0; i < 3; ++i) {
      s.accel[i] = static_cast<std::int32_t>(std::lround((*raw)[i] / kStandardGravityMps2 * options_.counts_per_g));
    }
    push_sample(s);
  }

  Autopilot autopilot_ = Autopilot::kArduPilot;  // from the first heartbeat, before streaming
  MavlinkOptions options_;
  AccelParamNames names_;
  std::uint32_t imu_msgid_ = kRawImu;
  std::uint8_t sysid_ = 1;
  std::uint8_t compid_ = 1;
  std::uint8_t tx_seq_ = 0;  // request_mutex_

  std::mutex request_mutex_;  // one request at a time
  std::mutex mutex_;          // guards match_, reply_, cal_
  std::condition_variable reply_cv_;
  std::function<bool(const Frame&)> match_;
  std::optional<Frame> reply_;
  BoardAccelCal cal_;

  // Reader thread only.
  FrameParser parser_;
};

}  // namespace

Result<std::unique_ptr<Device>> open_mavlink_device(std::unique_ptr<Transport> transport, MavlinkOptions options) {
  if (!transport) return fail(ErrorCode::kInvalidArgument, "mavlink: no transport");
  if (options.rate_hz == 0 || !(options.counts_per_g > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "mavlink: rate and counts_per_g must be > 0");
  }
  auto dev = std::make_unique<MavlinkDevice>(std::move(transport), std::move(options));
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace calib::drivers::mavlink
