// SPDX-License-Identifier: MIT
// Block statistics and the noise-adaptive still detector (see still_detector.hpp).
#include "calib/signal/still_detector.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace calib::signal {

void BlockStats::add(const drivers::Sample& s) {
  const Eigen::Vector3d u(s.accel[0], s.accel[1], s.accel[2]);
  if (n == 0) {
    ref = u;
    t_first_us = s.t_us;
  }
  const Eigen::Vector3d d = u - ref;
  sum += d;
  sum_outer += d * d.transpose();
  ++n;
  t_last_us = s.t_us;
  if ((s.flags & drivers::kSampleHasTemp) != 0) {
    temp_sum_c += s.temp_centi_c / 100.0;
    ++temp_n;
  }
}

void BlockStats::merge(const BlockStats& other) {
  if (other.n == 0) return;
  if (n == 0) {
    *this = other;
    return;
  }
  // Re-express other's sums about this block's reference point.
  const Eigen::Vector3d shift = other.ref - ref;
  const double m = other.n;
  sum_outer +=
      other.sum_outer + other.sum * shift.transpose() + shift * other.sum.transpose() + m * shift * shift.transpose();
  sum += other.sum + m * shift;
  n += other.n;
  temp_sum_c += other.temp_sum_c;
  temp_n += other.temp_n;
  t_first_us = std::min(t_first_us, other.t_first_us);
  t_last_us = std::max(t_last_us, other.t_last_us);
}

Eigen::Vector3d BlockStats::mean() const {
  if (n == 0) return Eigen::Vector3d::Zero();
  return ref + sum / n;
}

Eigen::Matrix3d BlockStats::cov() const {
  if (n < 2) return Eigen::Matrix3d::Zero();
  const Eigen::Vector3d d = sum / n;
  return (sum_outer - n * d * d.transpose()) / (n - 1);
}

Eigen::Vector3d BlockStats::stddev() const {
  return cov().diagonal().cwiseMax(0.0).cwiseSqrt();
}

double BlockStats::temp_c() const {
  return temp_n > 0 ? temp_sum_c / temp_n : std::numeric_limits<double>::quiet_NaN();
}

StillDetector::StillDetector(const StillDetectorConfig& config, double rate_hz) : config_(config) {
  block_samples_ = std::max(5, static_cast<int>(std::lround(config_.block_s * rate_hz)));
  noise_ = Eigen::Vector3d::Constant(config_.ceiling_units / config_.k_sigma);
}

Eigen::Vector3d StillDetector::threshold() const {
  return (config_.k_sigma * noise_).cwiseMax(config_.floor_units).cwiseMin(config_.ceiling_units);
}

void StillDetector::adapt_to_noise(const Eigen::Vector3d& noise_units, double ceiling_units) {
  config_.ceiling_units = std::max(config_.ceiling_units, ceiling_units);
  noise_ = noise_.cwiseMax(noise_units);
}

std::optional<BlockVerdict> StillDetector::push(const drivers::Sample& s) {
  block_.add(s);
  if (block_.n < block_samples_) return std::nullopt;
  BlockVerdict v;
  v.stats = block_;
  block_ = BlockStats{};
  v.threshold = threshold();
  const Eigen::Vector3d sd = v.stats.stddev();
  const Eigen::Vector3d ratio = sd.cwiseQuotient(v.threshold);
  const double worst = ratio.maxCoeff();
  v.still = worst <= 1.0;
  v.stillness = worst <= 1.0 ? 1.0 : 1.0 / worst;
  if (v.still) {
    const double w = learned_blocks_ == 0 ? 1.0 : config_.learn_rate;
    const Eigen::Vector3d var = noise_.cwiseProduct(noise_) * (1.0 - w) + sd.cwiseProduct(sd) * w;
    noise_ = var.cwiseSqrt();
    ++learned_blocks_;
  }
  return v;
}

}  // namespace calib::signal
