// SPDX-License-Identifier: MIT
// Test-only fakes for the session tests: a drivers::Device with a simulated truth model and
// flash (optionally refusing writes), an executor that runs jobs when the test says so, a
// manual clock and an observer that records everything the session reports.
#pragma once

#include <Eigen/Dense>
#include <deque>
#include <map>
#include <random>
#include <vector>

#include "calib/drivers/device.hpp"
#include "calib/session/session.hpp"
#include "calibd_wire/record_mapping.hpp"
#include "event_json.hpp"

namespace calib::test {

class FakeDevice final : public drivers::Device {
 public:
  FakeDevice(std::string serial, Eigen::Matrix3d k_mps2_per_count, Eigen::Vector3d bias_counts, double noise_counts,
             unsigned seed)
      : k_(std::move(k_mps2_per_count)), b_(std::move(bias_counts)), noise_(noise_counts), rng_(seed) {
    ident_.family = "fake";
    ident_.serial = std::move(serial);
    caps_.calibrated_output = true;
    caps_.flash_calibration = true;
    caps_.counts_per_g = 16384.0;
    caps_.range_g = 2;
    caps_.rate_hz = 100;
    caps_.flash_slots = 2;
  }

  const drivers::Identity& identity() const override { return ident_; }
  const drivers::Capabilities& capabilities() const override { return caps_; }
  Result<void> start_stream(drivers::SampleRing&) override { return {}; }
  Result<void> stop_stream() override { return {}; }
  drivers::StreamStats stats() const override { return {}; }
  bool gone() const override { return false; }
  Result<void> set_rate(std::uint32_t) override { return {}; }
  Result<void> set_output_mode(drivers::OutputMode mode) override {
    mode_ = mode;
    return {};
  }
  Result<drivers::CalibrationState> read_calibration() override { return drivers::wire::state_from_cal_info(info_); }
  Result<drivers::CalibrationState> write_calibration(const drivers::Calibration& value,
                                                      std::uint32_t generation) override {
    ++write_attempts_;
    if (nak_writes_) return fail(ErrorCode::kNak, "commit: NAK write_refused");
    auto record = drivers::wire::record_from_calibration(value, generation);
    if (!record) return fail(record.error().code, "record: " + record.error().message);
    previous_ = info_;
    info_.has_record = true;
    info_.generation = record->generation;
    info_.record = *record;
    info_.active_slot = static_cast<std::uint8_t>(record->generation % 2);
    return drivers::wire::state_from_cal_info(info_);
  }

  // Like the two-slot store: the record before the last write becomes active again.
  Result<drivers::CalibrationState> revert_calibration(std::uint32_t generation) override {
    if (!info_.has_record || info_.generation != generation) return fail(ErrorCode::kNak, "NAK generation_mismatch");
    info_ = previous_;
    previous_ = proto::CalInfo{};
    if (!info_.has_record) mode_ = drivers::OutputMode::kRaw;
    return drivers::wire::state_from_cal_info(info_);
  }

  // `n` samples in orientation `up` (unit, device frame), optionally with a motion ramp.
  std::vector<drivers::Sample> samples(const Eigen::Vector3d& up, int n, double g = 9.80665) {
    std::vector<drivers::Sample> out;
    std::normal_distribution<double> noise(0.0, noise_);
    const Eigen::Vector3d u_true = k_.inverse() * (g * up.normalized()) + b_;
    for (int i = 0; i < n; ++i) {
      drivers::Sample s;
      s.seq = seq_++;
      s.t_us = t_us_;
      t_us_ += 10000;
      Eigen::Vector3d u = u_true + Eigen::Vector3d(noise(rng_), noise(rng_), noise(rng_));
      if (mode_ == drivers::OutputMode::kCalibrated && info_.has_record) {
        const std::int32_t raw[3] = {static_cast<std::int32_t>(std::lround(u.x())),
                                     static_cast<std::int32_t>(std::lround(u.y())),
                                     static_cast<std::int32_t>(std::lround(u.z()))};
        float a[3];
        cal_record_apply(&info_.record, raw, 25.0F, a);
        for (int k = 0; k < 3; ++k) {
          s.accel[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(std::lround(a[k] * calibrated_gain_ * 1e6));
        }
        s.flags = drivers::kSampleCalibrated;
      } else {
        for (int k = 0; k < 3; ++k) s.accel[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(std::lround(u[k]));
      }
      out.push_back(s);
    }
    return out;
  }
  // A rotation between two orientations over n samples (the fixture moving).
  std::vector<drivers::Sample> move(const Eigen::Vector3d& from, const Eigen::Vector3d& to, int n) {
    std::vector<drivers::Sample> out;
    for (int i = 1; i <= n; ++i) {
      const double t = static_cast<double>(i) / n;
      Eigen::Vector3d dir = ((1 - t) * from.normalized() + t * to.normalized());
      if (dir.norm() < 1e-3) dir = from.unitOrthogonal();
      auto one = samples(dir.normalized(), 1);
      out.push_back(one.front());
    }
    return out;
  }

  void set_nak_writes(bool v) { nak_writes_ = v; }
  // A firmware bug: calibrated output off by this factor.
  void set_calibrated_gain(double g) { calibrated_gain_ = g; }
  void set_record(const cal_record& rec) {
    info_.has_record = true;
    info_.generation = rec.generation;
    info_.record = rec;
  }
  const proto::CalInfo& info() const { return info_; }
  drivers::OutputMode mode() const { return mode_; }
  int write_attempts() const { return write_attempts_; }
  const Eigen::Matrix3d& k() const { return k_; }
  const Eigen::Vector3d& b() const { return b_; }

 private:
  drivers::Identity ident_;
  drivers::Capabilities caps_;
  Eigen::Matrix3d k_;
  Eigen::Vector3d b_;
  double noise_;
  std::mt19937 rng_;
  std::uint32_t seq_ = 0;
  std::uint64_t t_us_ = 1000000;
  drivers::OutputMode mode_ = drivers::OutputMode::kRaw;
  proto::CalInfo info_{};
  proto::CalInfo previous_{};
  bool nak_writes_ = false;
  double calibrated_gain_ = 1.0;
  int write_attempts_ = 0;
};

// Jobs run when run_all() is called (like a worker whose continuations are posted back).
class QueueExecutor final : public runtime::Executor {
 public:
  void submit(runtime::WorkerJob job) override { jobs_.push_back(std::move(job)); }
  int run_all() {
    int n = 0;
    while (!jobs_.empty()) {
      auto job = std::move(jobs_.front());
      jobs_.pop_front();
      if (auto next = job()) next();
      ++n;
    }
    return n;
  }
  std::size_t pending() const { return jobs_.size(); }

 private:
  std::deque<runtime::WorkerJob> jobs_;
};

struct Recorder final : session::SessionObserver {
  std::vector<nlohmann::json> events;
  std::map<std::string, std::map<int, solver::PoseWindow>> windows;
  std::map<std::string, std::map<int, std::vector<drivers::Sample>>> raw_samples;  // serial → pose → samples
  std::vector<session::DeviceOutcome> outcomes;
  struct Write {
    std::string serial;
    std::optional<std::uint32_t> old_gen, new_gen;
    std::string error;
  };
  std::vector<Write> writes;
  std::vector<session::SessionState> states;

  // Kept as io.calibd JSON, so the tests see what a subscriber sees.
  Result<void> on_event(const std::string& id, const session::SessionEvent& e) override {
    events.push_back(service::event_json(id, e));
    return {};
  }
  Result<void> on_pose_window(const std::string&, const std::string& serial, int pose, const solver::PoseWindow& w,
                              std::span<const drivers::Sample> raw) override {
    windows[serial][pose] = w;
    raw_samples[serial][pose].assign(raw.begin(), raw.end());
    return {};
  }
  Result<void> on_pose_status(const std::string&, int, session::PoseStatus) override { return {}; }
  Result<void> on_outcome(const std::string&, const session::DeviceOutcome& o) override {
    outcomes.push_back(o);
    return {};
  }
  Result<void> on_flash_begin(const std::string&, const std::string&, std::uint32_t) override { return {}; }
  Result<void> on_flash_write(const std::string&, const std::string& serial, std::uint32_t,
                              std::optional<std::uint32_t> o, std::optional<std::uint32_t> n,
                              const std::string& err) override {
    writes.push_back({serial, o, n, err});
    return {};
  }
  Result<void> on_state(const std::string&, session::SessionState s, double) override {
    states.push_back(s);
    return {};
  }
  std::vector<flash::LostRecord> lost;  // restores pending
  Result<void> on_restore_pending(const std::string&, const std::string&, std::uint32_t,
                                  const flash::LostRecord& record) override {
    lost.push_back(record);
    return {};
  }

  int count(const std::string& type) const {
    int n = 0;
    for (const auto& e : events) n += e.value("type", "") == type ? 1 : 0;
    return n;
  }
  std::vector<std::string> retry_reasons() const {
    std::vector<std::string> out;
    for (const auto& e : events) {
      if (e.value("type", "") == "retry") out.push_back(e["retry"]["reason"].get<std::string>());
    }
    return out;
  }
};

// A plausible MEMS accelerometer: ±2 g at 16384 counts/g, a few % scale error, small
// misalignment (lower triangular K), offsets of some hundred counts.
inline Eigen::Matrix3d truth_k(double skew = 1.0) {
  const double s = 9.80665 / 16384.0;
  Eigen::Matrix3d k;
  k << s * 1.012, 0, 0, s * 0.004 * skew, s * 0.991, 0, -s * 0.003 * skew, s * 0.002 * skew, s * 1.007;
  return k;
}

}  // namespace calib::test
