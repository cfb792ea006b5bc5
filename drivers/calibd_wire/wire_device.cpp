// SPDX-License-Identifier: MIT
// The calibd-wire device class. Problem: one byte stream carries both unsolicited sample
// batches (up to thousands per second) and replies to requests from another thread; the
// device may be unplugged at any moment, may send garbage after hotplug, may NAK, may lose
// or reorder nothing but can drop frames. Survives: garbage and torn frames (FrameDecoder
// resyncs, counted as rejected), late replies after a retry (dropped by the mailbox),
// device gone mid-request (every waiter woken with kDeviceGone), a full ring (counted
// overrun, the reader never blocks), sequence jumps (counted gaps).
//
// Flash write-back maps the Calibration to a cal_record (record_mapping.hpp) and runs
// wire::write_calibration_sequence (cal_write.hpp) over this class's CAL_* requests. The
// reader thread, ring port and statistics come from StreamingDevice.
#include "calib/drivers/wire_device.hpp"

#include <array>
#include <mutex>

#include "calib/drivers/streaming_device.hpp"
#include "calibd_wire/cal_write.hpp"
#include "calibd_wire/mailbox.hpp"
#include "calibd_wire/record_mapping.hpp"

namespace calib::drivers {
namespace {

using proto::MsgType;
using wire::Reply;

Error with_context(const Error& e, const std::string& context) {
  return Error{e.code, context + ": " + e.message};
}

class WireDevice final : public StreamingDevice, private wire::CalRequests {
 public:
  WireDevice(std::unique_ptr<Transport> transport, WireOptions options)
      : StreamingDevice(std::move(transport), "calibd-wire"), options_(options) {}

  ~WireDevice() override { stop_reader(); }

  Result<void> start() {
    if (auto r = start_reader(); !r) return r;
    return probe();
  }

  Result<void> set_rate(std::uint32_t rate_hz) override {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_u32(rate_hz, p);
    auto r = request(MsgType::kSetRate, std::span(p.data(), n), MsgType::kAck, options_.request_timeout_ms);
    if (!r) return std::unexpected(with_context(r.error(), "set rate"));
    set_declared_rate(rate_hz);
    return {};
  }

  Result<void> set_output_mode(OutputMode mode) override {
    proto::PayloadBuffer p{};
    const auto wire_mode = mode == OutputMode::kCalibrated ? proto::OutputMode::kCalibrated : proto::OutputMode::kRaw;
    const std::size_t n = proto::encode_output_mode(wire_mode, p);
    auto r = request(MsgType::kSetOutputMode, std::span(p.data(), n), MsgType::kAck, options_.request_timeout_ms);
    if (!r) return std::unexpected(with_context(r.error(), "set output mode"));
    return {};
  }

  Result<CalibrationState> read_calibration() override {
    auto r = cal_read();
    if (!r) return std::unexpected(with_context(r.error(), "read calibration"));
    return wire::state_from_cal_info(*r);
  }

  Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) override {
    if (!caps_.flash_calibration) {
      return fail(ErrorCode::kUnsupported, name() + ": device has no flash calibration");
    }
    if (generation == 0) return fail(ErrorCode::kInvalidArgument, "record: generation 0 is the factory state");
    auto record = wire::record_from_calibration(value, generation);
    if (!record) return fail(record.error().code, "record: " + record.error().message);
    auto info = wire::write_calibration_sequence(*this, *record);
    if (!info) return std::unexpected(info.error());
    return wire::state_from_cal_info(*info);
  }

  StoragePlan plan_storage(const Calibration& wanted) const override {
    if (!caps_.flash_calibration) return Device::plan_storage(wanted);
    return wire::plan_record_storage(wanted);
  }

  Result<CalibrationState> revert_calibration(std::uint32_t generation) override {
    if (!caps_.flash_calibration) {
      return fail(ErrorCode::kUnsupported, name() + ": device has no flash calibration");
    }
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_u32(generation, p);
    int attempts = 0;
    auto r = cal_request(MsgType::kCalRevert, std::span(p.data(), n), options_.flash_timeout_ms, &attempts);
    // A retried revert whose first attempt succeeded (reply lost) is NAKed
    // generation_mismatch; CAL_READ tells whether the record was dropped.
    if (!r && r.error().code == ErrorCode::kNak && attempts > 1) {
      auto now = cal_read();
      if (now && (!now->has_record || now->generation != generation)) r = now;
    }
    if (!r) return std::unexpected(with_context(r.error(), "revert"));
    return wire::state_from_cal_info(*r);
  }

  // wire::CalRequests, used by the write sequence.
  Result<proto::CalInfo> cal_read() override { return cal_request(MsgType::kCalRead, {}, options_.request_timeout_ms); }
  Result<void> cal_stage(const cal_record& record) override {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_cal_record(record, p);
    auto r = request(MsgType::kCalStage, std::span(p.data(), n), MsgType::kAck, options_.request_timeout_ms);
    if (!r) return std::unexpected(r.error());
    return {};
  }
  Result<proto::CalInfo> cal_read_staged() override {
    return cal_request(MsgType::kCalReadStaged, {}, options_.request_timeout_ms);
  }
  Result<proto::CalInfo> cal_commit(std::uint32_t generation, int& attempts_used) override {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_u32(generation, p);
    return cal_request(MsgType::kCalCommit, std::span(p.data(), n), options_.flash_timeout_ms, &attempts_used);
  }
  Result<proto::CalInfo> cal_confirm(std::uint32_t generation) override {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_u32(generation, p);
    return cal_request(MsgType::kCalConfirm, std::span(p.data(), n), options_.flash_timeout_ms);
  }

 private:
  Result<void> on_stream_start() override {
    auto r = request(MsgType::kStreamStart, {}, MsgType::kAck, options_.request_timeout_ms);
    if (!r) return std::unexpected(with_context(r.error(), "stream start"));
    return {};
  }

  Result<void> on_stream_stop() override {
    auto r = request(MsgType::kStreamStop, {}, MsgType::kAck, options_.request_timeout_ms);
    if (!r && r.error().code != ErrorCode::kDeviceGone) return std::unexpected(with_context(r.error(), "stream stop"));
    return {};
  }

  Result<proto::CalInfo> cal_request(MsgType type, std::span<const std::uint8_t> payload, int timeout_ms,
                                     int* attempts_used = nullptr) {
    auto r = request(type, payload, MsgType::kCalInfo, timeout_ms, attempts_used);
    if (!r) return std::unexpected(r.error());
    auto info = proto::parse_cal_info(r->payload);
    if (!info) return fail(ErrorCode::kProtocol, name() + ": bad CAL_INFO: " + info.error().message);
    return info;
  }

  // One request: sent, then re-sent with the same seq on timeout (proto/wire/README.md §6),
  // up to 1 + request_retries attempts (every request is safe to repeat). NAK and unexpected
  // types are errors.
  // `attempts_used` (optional) tells the caller whether a retry happened.
  Result<Reply> request(MsgType type, std::span<const std::uint8_t> payload, MsgType expected, int timeout_ms,
                        int* attempts_used = nullptr) {
    std::lock_guard call_lock(call_mutex_);
    const int attempts = 1 + options_.request_retries;
    auto r = exchange(type, payload, timeout_ms, attempts, attempts_used);
    if (!r) return std::unexpected(r.error());
    if (r->type == MsgType::kNak) {
      auto nak = proto::parse_nak(r->payload);
      const std::string why = nak ? std::string(proto::nak_code_name(nak->code)) + " (code " +
                                        std::to_string(static_cast<int>(nak->code)) + ")"
                                  : "unparsable NAK";
      return fail(ErrorCode::kNak, std::string(proto::msg_type_name(type)) + " refused: " + why);
    }
    if (r->type == MsgType::kAck) {
      auto ack = proto::parse_ack(r->payload);
      if (!ack || ack->acked_type != type) {
        return fail(ErrorCode::kProtocol, std::string(proto::msg_type_name(type)) + " got an ACK for another request");
      }
    }
    if (r->type != expected) {
      return fail(ErrorCode::kProtocol, std::string(proto::msg_type_name(type)) + " answered with " +
                                            std::string(proto::msg_type_name(r->type)));
    }
    return r;
  }

  Result<Reply> exchange(MsgType type, std::span<const std::uint8_t> payload, int timeout_ms, int attempts,
                         int* attempts_used) {
    if (gone()) return std::unexpected(gone_error());
    const std::uint16_t seq = next_seq_++;
    proto::EncodedFrame frame{};
    auto n = proto::encode_frame(type, seq, payload, frame);
    if (!n) return std::unexpected(n.error());
    for (int attempt = 1; attempt <= attempts; ++attempt) {
      if (attempts_used != nullptr) *attempts_used = attempt;
      mailbox_.expect(seq);
      auto w = transport().write(std::span(frame.data(), *n), options_.write_timeout_ms);
      if (!w) {
        mailbox_.cancel(seq);
        if (w.error().code == ErrorCode::kDeviceGone) mark_gone(w.error());
        return std::unexpected(w.error());
      }
      auto r = mailbox_.wait(seq, std::chrono::milliseconds(timeout_ms));
      if (r || r.error().code != ErrorCode::kTimeout) return r;
    }
    return fail(ErrorCode::kTimeout, name() + ": " + std::string(proto::msg_type_name(type)) + " unanswered after " +
                                         std::to_string(attempts) + " attempt(s) of " + std::to_string(timeout_ms) +
                                         " ms");
  }

  Result<void> probe() {
    // A lone delimiter terminates any partial frame the device may be holding.
    const std::array<std::uint8_t, 1> delimiter{0};
    if (auto w = transport().write(delimiter, options_.write_timeout_ms); !w) {
      return std::unexpected(with_context(w.error(), "probe"));
    }
    auto r = [&] {
      std::lock_guard call_lock(call_mutex_);
      return exchange(MsgType::kGetInfo, {}, options_.probe_timeout_ms, options_.probe_attempts, nullptr);
    }();
    if (!r) return fail(r.error().code, name() + ": probe (GET_INFO): " + r.error().message);
    if (r->type != MsgType::kInfo) {
      return fail(ErrorCode::kProtocol, name() + ": probe answered with " + std::string(proto::msg_type_name(r->type)));
    }
    auto info = proto::parse_info(r->payload);
    if (!info) return fail(ErrorCode::kProtocol, name() + ": bad INFO: " + info.error().message);
    if (info->serial.empty()) return fail(ErrorCode::kProtocol, name() + ": INFO has no serial number");
    set_identity(Identity{"calibd-wire", info->vendor, info->model, info->serial, info->firmware});
    caps_.gyro = (info->capabilities & proto::kCapGyro) != 0;
    caps_.temperature = (info->capabilities & proto::kCapTemperature) != 0;
    caps_.calibrated_output = (info->capabilities & proto::kCapCalibratedOutput) != 0;
    caps_.flash_calibration = (info->capabilities & proto::kCapFlashCalibration) != 0;
    caps_.range_g = info->range_g;
    caps_.counts_per_g = info->counts_per_g;
    caps_.rates_hz = info->rates_hz;
    caps_.rate_hz = info->rate_hz;
    caps_.flash_slots = info->flash_slots;
    return {};
  }

  void on_gone(const Error& why) override { mailbox_.fail_all(Error{ErrorCode::kDeviceGone, why.message}); }

  // Reader thread.
  void on_bytes(std::span<const std::uint8_t> bytes) override {
    decoder_.feed(bytes, [this](const proto::FrameView& f) { on_frame(f); });
    publish_decoder_stats();
  }

  void on_frame(const proto::FrameView& f) {
    switch (f.header.type) {
      case MsgType::kSamples: {
        if (!proto::parse_samples(f.payload, batch_)) {
          frames_rejected_extra_++;
          return;
        }
        for (std::uint8_t i = 0; i < batch_.count; ++i) {
          const proto::Sample& w = batch_.samples[i];
          samples_[i] = Sample{w.seq, w.t_us, w.accel, w.gyro, w.temp_centi_c, w.flags};
        }
        push_samples(std::span<const Sample>(samples_.data(), batch_.count));
        return;
      }
      case MsgType::kAck: {
        auto ack = proto::parse_ack(f.payload);
        deliver(ack ? ack->acked_seq : f.header.seq, f);
        return;
      }
      case MsgType::kNak: {
        auto nak = proto::parse_nak(f.payload);
        deliver(nak ? nak->refused_seq : f.header.seq, f);
        return;
      }
      default:
        deliver(f.header.seq, f);
        return;
    }
  }

  void publish_decoder_stats() {
    set_framing_counts(decoder_.stats().frames_rejected + frames_rejected_extra_, decoder_.stats().bytes_discarded);
  }

  // Stats first, so a caller woken by this reply sees the counts of everything before it.
  void deliver(std::uint16_t seq, const proto::FrameView& f) {
    publish_decoder_stats();
    mailbox_.deliver(seq, Reply{f.header.type, {f.payload.begin(), f.payload.end()}});
  }

  WireOptions options_;

  std::mutex call_mutex_;  // one request at a time
  std::uint16_t next_seq_ = 1;
  wire::Mailbox mailbox_;

  // Reader thread only.
  proto::FrameDecoder decoder_;
  proto::SampleBatch batch_{};
  std::array<Sample, proto::kMaxSamplesPerBatch> samples_{};
  std::uint64_t frames_rejected_extra_ = 0;
};

}  // namespace

Result<std::unique_ptr<Device>> open_wire_device(std::unique_ptr<Transport> transport, WireOptions options) {
  if (!transport) return fail(ErrorCode::kInvalidArgument, "open_wire_device: no transport");
  auto dev = std::make_unique<WireDevice>(std::move(transport), options);
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace calib::drivers
