// SPDX-License-Identifier: MIT
// Noise-adaptive still detector.
//
// Problem: decide quickly and reliably whether a device is at rest, on any sensor, without
// knowing its noise in advance, so that a pose can be collected as soon as a rig settles.
// Samples are grouped into short non-overlapping blocks (default 0.1 s). A block is still
// when every axis' sample standard deviation is below k·σ̂ (σ̂ = the device's own noise,
// learned as an exponential average over blocks judged still), clamped between an absolute
// floor (quantisation) and a ceiling (above which nothing is still, which also bootstraps the
// estimate). A still block's samples are kept as a BlockStats so they count toward the
// collection: the detection latency is at most one block.
// Survives: bursts of motion (σ̂ only learns from still blocks), sensors with different noise
// per axis (per-axis σ̂), any sample rate (block length in samples comes from the rate).
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>

#include "calib/drivers/sample.hpp"

namespace calib::signal {

// Sufficient statistics of a run of samples; additive, so blocks merge exactly.
struct BlockStats {
  int n = 0;
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Matrix3d sum_outer = Eigen::Matrix3d::Zero();  // Σ (u − ref)(u − ref)ᵀ
  Eigen::Vector3d ref = Eigen::Vector3d::Zero();        // shift for numerical stability
  double temp_sum_c = 0.0;
  int temp_n = 0;
  std::uint64_t t_first_us = 0;
  std::uint64_t t_last_us = 0;

  void add(const drivers::Sample& s);
  void merge(const BlockStats& other);
  Eigen::Vector3d mean() const;
  Eigen::Matrix3d cov() const;  // per-sample (unbiased) covariance
  Eigen::Vector3d stddev() const;
  double temp_c() const;  // NaN when no sample carried a temperature
};

struct StillDetectorConfig {
  double block_s = 0.1;        // block length
  double k_sigma = 3.0;        // still if block σ ≤ k·σ̂ on every axis
  double floor_units = 0.5;    // lowest threshold (input units, e.g. counts)
  double ceiling_units = 0.0;  // highest threshold; never still above it
  double learn_rate = 0.1;     // EMA weight of a new still block in σ̂²
};

struct BlockVerdict {
  BlockStats stats;
  bool still = false;
  Eigen::Vector3d threshold = Eigen::Vector3d::Zero();  // per axis, input units
  double stillness = 0.0;                               // 1 = comfortably still, → 0 as motion grows
};

class StillDetector {
 public:
  StillDetector(const StillDetectorConfig& config, double rate_hz);

  // Feeds one sample; returns a verdict each time a block completes.
  std::optional<BlockVerdict> push(const drivers::Sample& s);
  // Drops the partial block (after a mode switch or a gap).
  void reset_block() { block_ = BlockStats{}; }

  int block_samples() const noexcept { return block_samples_; }
  // Learned per-axis noise σ̂ (input units); ceiling/k until learned.
  const Eigen::Vector3d& noise() const noexcept { return noise_; }
  bool noise_learned() const noexcept { return learned_blocks_ > 0; }
  Eigen::Vector3d threshold() const;
  double ceiling() const noexcept { return config_.ceiling_units; }
  // Accepts a noise measured while the device rested but was never judged still (its noise
  // above the ceiling): the ceiling becomes `ceiling_units` and σ̂ at least `noise_units`.
  void adapt_to_noise(const Eigen::Vector3d& noise_units, double ceiling_units);

 private:
  StillDetectorConfig config_;
  int block_samples_ = 10;
  BlockStats block_;
  Eigen::Vector3d noise_;
  int learned_blocks_ = 0;
};

}  // namespace calib::signal
