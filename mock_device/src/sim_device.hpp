// SPDX-License-Identifier: MIT
// One simulated IMU: firmware (request handler + flash store) + sensor + sample streamer
// behind a pty, driven by the shared rig. The streamer paces samples by the monotonic
// clock: sample k of a stream is taken at stream_start + k·period and sent in batches
// (about 250 frames/s at most: 32 samples per frame at 8000 Hz), so the rate never drifts
// however late the event loop wakes. When the host stops reading, sample frames beyond
// a bounded output queue are dropped (their sequence numbers stay used, so the host
// sees the gap); replies are always queued.
#pragma once

#include <cstdint>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "faults.hpp"
#include "firmware.hpp"
#include "nor_flash.hpp"
#include "pty_endpoint.hpp"
#include "rig.hpp"
#include "sensor.hpp"
#include "traffic_log.hpp"

namespace calib::mock {

struct SimDeviceConfig {
  int index = 0;
  TruthParams truth;
  SensorConfig sensor;
  std::uint64_t noise_seed = 1;
  double noise_density_ug_rthz = 150.0;
  bool noise_from_truth = false;  // --truth FILE gave noise_counts at the power-on rate
  FirmwareConfig firmware;
  FaultConfig faults;
  std::uint64_t fault_seed = 1;
  bool gyro = false;
  bool temperature = false;
  std::optional<std::int32_t> stuck_accel_counts;  // every sample's raw accel, all axes
  double temp_start_c = 25.0;
  double temp_drift_c_per_min = 0.0;
};

class SimDevice {
 public:
  SimDevice(SimDeviceConfig config, std::unique_ptr<NorFlash> flash, std::unique_ptr<PtyEndpoint> pty, const Rig& rig,
            std::int64_t now_ns);

  int fd() const noexcept { return pty_->fd(); }
  const PtyEndpoint& pty() const noexcept { return *pty_; }
  void set_recorder(TrafficRecorder* recorder, std::int64_t epoch_ns) {
    recorder_ = recorder;
    record_epoch_ns_ = epoch_ns;
  }

  void on_readable(std::int64_t now_ns);  // host bytes → firmware → replies
  void pump(std::int64_t now_ns);         // due samples → frames; flush the output queue
  std::int64_t next_deadline_ns() const;  // when pump() next has work (INT64_MAX: none)
  bool has_pending_output() const noexcept { return !out_.empty(); }

  const TruthParams& truth() const noexcept { return sensor_.truth(); }
  bool take_truth_changed() noexcept { return std::exchange(truth_changed_, false); }
  bool take_committed() noexcept { return std::exchange(committed_, false); }
  nlohmann::json stats_json() const;

  // Noise σ (counts) for the current rate.
  Eigen::Vector3d current_noise_counts() const;

 private:
  void queue_frame(std::span<const std::uint8_t> frame, bool droppable);
  void emit_batch(std::uint64_t first_index, std::uint32_t count);
  std::uint32_t batch_size() const;
  std::uint8_t sample_flags() const;
  double temp_c(std::int64_t t_ns) const;

  SimDeviceConfig config_;
  std::unique_ptr<NorFlash> flash_;
  std::unique_ptr<PtyEndpoint> pty_;
  const Rig& rig_;
  Firmware firmware_;
  Sensor sensor_;
  FaultInjector faults_;
  proto::FrameDecoder decoder_;
  std::vector<std::uint8_t> out_;
  TrafficRecorder* recorder_ = nullptr;
  std::int64_t record_epoch_ns_ = 0;
  Eigen::Vector3d power_on_noise_counts_;

  std::int64_t power_on_ns_;
  std::int64_t stream_start_ns_ = 0;
  std::uint64_t stream_emitted_ = 0;   // samples taken in this stream
  std::uint32_t next_sample_seq_ = 0;  // since power-on
  bool truth_changed_ = false;
  bool committed_ = false;

  std::uint64_t frames_sent_ = 0;
  std::uint64_t samples_sent_ = 0;
  std::uint64_t bytes_sent_ = 0;
  std::uint64_t frames_received_ = 0;
  std::uint64_t frames_dropped_backpressure_ = 0;
  std::uint64_t reboots_ = 0;
};

}  // namespace calib::mock
