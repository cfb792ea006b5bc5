// SPDX-License-Identifier: MIT
// Simulated IMU: request handling, sample pacing and output queue (see sim_device.hpp).
#include "sim_device.hpp"

#include <algorithm>
#include <climits>
#include <cmath>

namespace calib::mock {
namespace {

constexpr std::size_t kMaxQueuedBytes = std::size_t{256} * 1024;
constexpr double kMaxFramesPerSecond = 250.0;

std::int32_t to_micro_mps2(float a_mps2) {
  const double v = std::round(static_cast<double>(a_mps2) * 1e6);  // half away from zero (wire §4.5)
  if (!std::isfinite(v)) return 0;
  return static_cast<std::int32_t>(std::clamp(v, static_cast<double>(INT32_MIN), static_cast<double>(INT32_MAX)));
}

}  // namespace

SimDevice::SimDevice(SimDeviceConfig config, std::unique_ptr<NorFlash> flash, std::unique_ptr<PtyEndpoint> pty,
                     const Rig& rig, std::int64_t now_ns)
    : config_(std::move(config)),
      flash_(std::move(flash)),
      pty_(std::move(pty)),
      rig_(rig),
      firmware_(config_.firmware, *flash_),
      sensor_(config_.truth, config_.sensor, config_.noise_seed),
      faults_(config_.faults, config_.fault_seed),
      power_on_ns_(now_ns) {
  power_on_noise_counts_ = config_.truth.noise_counts;
  sensor_.set_noise_counts(current_noise_counts());
  out_.push_back(0x00);  // wire §2: one delimiter before the first frame after power-on
}

Eigen::Vector3d SimDevice::current_noise_counts() const {
  const double rate = firmware_.rate_hz();
  if (config_.noise_from_truth) {
    return power_on_noise_counts_ * std::sqrt(rate / static_cast<double>(config_.firmware.info.rate_hz));
  }
  const double s = noise_sigma_counts(config_.noise_density_ug_rthz, rate, config_.sensor.counts_per_g);
  return Eigen::Vector3d::Constant(s);
}

void SimDevice::queue_frame(std::span<const std::uint8_t> frame, bool droppable) {
  if (droppable && out_.size() > kMaxQueuedBytes) {
    ++frames_dropped_backpressure_;
    return;
  }
  ++frames_sent_;
  faults_.apply(frame, out_);
}

void SimDevice::on_readable(std::int64_t now_ns) {
  std::array<std::uint8_t, 4096> buf{};
  for (;;) {
    const std::size_t n = pty_->read_some(buf);
    if (n == 0) break;
    if (recorder_) {
      recorder_->add(static_cast<std::uint64_t>((now_ns - record_epoch_ns_) / 1000), Direction::kHostToDevice,
                     buf.data(), n);
    }
    decoder_.feed(std::span(buf.data(), n), [&](const proto::FrameView& frame) {
      ++frames_received_;
      std::vector<std::uint8_t> reply;
      const FirmwareEvents ev = firmware_.handle(frame, reply);
      if (!reply.empty()) queue_frame(reply, false);
      if (ev.rebooted) {
        ++reboots_;
        out_.push_back(0x00);  // fresh start for the host's decoder, as at power-on
        power_on_ns_ = now_ns;
        next_sample_seq_ = 0;
        sensor_.set_noise_counts(current_noise_counts());
        truth_changed_ = true;
      }
      if (ev.rate_changed) {
        sensor_.set_noise_counts(current_noise_counts());
        truth_changed_ = true;
      }
      if (ev.stream_started) {
        stream_start_ns_ = now_ns;
        stream_emitted_ = 0;
      }
      if (ev.committed) committed_ = true;
    });
  }
}

std::uint8_t SimDevice::sample_flags() const {
  std::uint8_t flags = 0;
  if (config_.gyro) flags |= proto::kSampleHasGyro;
  if (config_.temperature) flags |= proto::kSampleHasTemp;
  if (firmware_.output_mode() == proto::OutputMode::kCalibrated && firmware_.active_record()) {
    flags |= proto::kSampleCalibrated;
  }
  return flags;
}

std::uint32_t SimDevice::batch_size() const {
  const double per_frame = std::ceil(firmware_.rate_hz() / kMaxFramesPerSecond);
  const auto cap = static_cast<double>(proto::max_samples_per_batch(sample_flags()));
  return static_cast<std::uint32_t>(std::clamp(per_frame, 1.0, std::max(1.0, cap)));
}

double SimDevice::temp_c(std::int64_t t_ns) const {
  return config_.temp_start_c + config_.temp_drift_c_per_min * (static_cast<double>(t_ns) * 1e-9 / 60.0);
}

void SimDevice::emit_batch(std::uint64_t first_index, std::uint32_t count) {
  const std::uint64_t period_ns = 1'000'000'000ULL / firmware_.rate_hz();
  proto::SampleBatch batch;
  batch.first_seq = next_sample_seq_;
  const std::int64_t first_t_ns = stream_start_ns_ + static_cast<std::int64_t>(first_index * period_ns);
  batch.t0_us = static_cast<std::uint64_t>((first_t_ns - power_on_ns_) / 1000);
  batch.period_ns = static_cast<std::uint32_t>(period_ns);
  batch.flags = sample_flags();
  batch.count = static_cast<std::uint8_t>(count);
  const auto& rec = firmware_.active_record();
  const TruthParams& truth = sensor_.truth();
  for (std::uint32_t i = 0; i < count; ++i) {
    const std::int64_t t_ns = first_t_ns + static_cast<std::int64_t>(i * period_ns);
    const RigKinematics k = rig_.kinematics(static_cast<double>(t_ns) * 1e-9);
    const Eigen::Vector3d f_dev = truth.mounting.transpose() * k.specific_force_mps2;
    const Eigen::Vector3d w_dev = truth.mounting.transpose() * k.omega_dps;
    const double temp = temp_c(t_ns);
    const RawReading raw = sensor_.read(f_dev, w_dev, temp);
    proto::Sample& s = batch.samples[i];
    s.flags = batch.flags;
    s.accel = raw.accel;
    if (config_.stuck_accel_counts) s.accel.fill(*config_.stuck_accel_counts);
    if (batch.flags & proto::kSampleCalibrated) {
      float out[3];
      // Without a temperature channel the device applies the record at its reference temperature.
      const float apply_temp_c = config_.temperature ? static_cast<float>(temp) : rec->ref_temp_c;
      cal_record_apply(&*rec, raw.accel.data(), apply_temp_c, out);
      const float gain = config_.firmware.fail_step == FirmwareConfig::FailStep::kApply ? 0.1F : 1.0F;
      for (int a = 0; a < 3; ++a) s.accel[static_cast<std::size_t>(a)] = to_micro_mps2(gain * out[a]);
    }
    if (config_.gyro) s.gyro = raw.gyro;
    if (config_.temperature) s.temp_centi_c = raw.temp_centi_c;
  }
  next_sample_seq_ += count;
  samples_sent_ += count;
  proto::PayloadBuffer payload{};
  const auto n = proto::encode_samples(batch, payload);
  if (!n) return;
  proto::EncodedFrame frame{};
  const auto m =
      proto::encode_frame(proto::MsgType::kSamples, firmware_.next_tx_seq(), std::span(payload.data(), *n), frame);
  if (m) queue_frame(std::span(frame.data(), *m), true);
}

void SimDevice::pump(std::int64_t now_ns) {
  if (firmware_.streaming() && now_ns >= stream_start_ns_) {
    const std::uint64_t period_ns = 1'000'000'000ULL / firmware_.rate_hz();
    const std::uint64_t due = static_cast<std::uint64_t>(now_ns - stream_start_ns_) / period_ns + 1;
    const std::uint32_t batch = batch_size();
    while (due - stream_emitted_ >= batch) {
      emit_batch(stream_emitted_, batch);
      stream_emitted_ += batch;
    }
  }
  if (!out_.empty()) {
    const std::size_t n = pty_->write_some(out_);
    if (n > 0) {
      bytes_sent_ += n;
      if (recorder_) {
        recorder_->add(static_cast<std::uint64_t>((now_ns - record_epoch_ns_) / 1000), Direction::kDeviceToHost,
                       out_.data(), n);
      }
      out_.erase(out_.begin(), out_.begin() + static_cast<std::ptrdiff_t>(n));
    }
  }
}

std::int64_t SimDevice::next_deadline_ns() const {
  if (!firmware_.streaming()) return INT64_MAX;
  const std::uint64_t period_ns = 1'000'000'000ULL / firmware_.rate_hz();
  const std::uint64_t last_index = stream_emitted_ + batch_size() - 1;  // completes the next batch
  return stream_start_ns_ + static_cast<std::int64_t>(last_index * period_ns);
}

nlohmann::json SimDevice::stats_json() const {
  const FaultCounters& f = faults_.counters();
  const proto::DecoderStats& d = decoder_.stats();
  return {
      {"index", config_.index},
      {"serial", sensor_.truth().serial},
      {"frames_sent", frames_sent_},
      {"samples_sent", samples_sent_},
      {"bytes_sent", bytes_sent_},
      {"frames_received", frames_received_},
      {"frames_rejected", d.frames_rejected},
      {"bytes_discarded", d.bytes_discarded},
      {"naks_sent", firmware_.naks_sent()},
      {"frames_dropped_backpressure", frames_dropped_backpressure_},
      {"reboots", reboots_},
      {"commits", firmware_.commits()},
      {"flash_ops_total", flash_->ops()},
      {"flash_ops_last_update", firmware_.flash_ops_last_update()},
      {"faults",
       {{"corrupted_bytes", f.corrupted_bytes},
        {"garbage_bursts", f.garbage_bursts},
        {"garbage_bytes", f.garbage_bytes},
        {"dropped_frames", f.dropped_frames},
        {"refused_writes", firmware_.writes_refused()}}},
  };
}

}  // namespace calib::mock
