// SPDX-License-Identifier: MIT
// Why a device is never still: watches the blocks the still detector refuses.
//
// Problem: the still detector's ceiling (thresholds.still_threshold_mps2) is fixed, and a
// sensor whose own noise is above it (a hobby MPU-6050 at 8 mg) is never still, even on a
// bench. The watch keeps the last window_s of refused blocks; when their means stay put
// (range per axis ≤ steady_k·σ: the fixture rests, the spread is the sensor's own) it
// measures the noise σ as the per-axis median block σ. If k·σ is within max_threshold it
// proposes that as the new ceiling (kAdapt); otherwise the device is too noisy to tell
// stillness from motion (kTooNoisy), once per not-still stretch.
// Survives: a moving fixture (its block means wander: nothing is proposed), short still
// blocks between refused ones (the window restarts), single outlier blocks (median).
#pragma once

#include <Eigen/Core>
#include <deque>
#include <optional>

#include "calib/signal/still_detector.hpp"

namespace calib::session {

struct NoiseWatchConfig {
  int window_blocks = 20;            // refused blocks looked at (2 s of 0.1 s blocks)
  double k_sigma = 3.0;              // the ceiling proposed is k·σ
  double steady_k = 4.0;             // at rest: block means within steady_k·σ per axis
  double max_threshold_units = 0.0;  // never propose a ceiling above this
};

struct NoiseFinding {
  enum class Kind { kAdapt, kTooNoisy };
  Kind kind = Kind::kAdapt;
  Eigen::Vector3d noise_units = Eigen::Vector3d::Zero();  // measured σ per axis
  int axis = 0;                                           // the noisiest axis (0 x, 1 y, 2 z)
  double threshold_units = 0.0;                           // kAdapt: the new ceiling; kTooNoisy: max_threshold_units
};

class NoiseWatch {
 public:
  explicit NoiseWatch(const NoiseWatchConfig& config) : config_(config) {}

  // A block the detector refused; a finding when the window shows a resting, too noisy device.
  std::optional<NoiseFinding> refused(const signal::BlockStats& block);
  // A block judged still: the stretch of refusals is over.
  void still();

 private:
  NoiseWatchConfig config_;
  std::deque<Eigen::Vector3d> sigma_;
  std::deque<Eigen::Vector3d> mean_;
  bool too_noisy_reported_ = false;
};

}  // namespace calib::session
