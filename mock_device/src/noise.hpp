// SPDX-License-Identifier: MIT
// White sensor noise. A density ρ (µg/√Hz) at output data rate f gives a per-sample
// standard deviation σ = ρ·√(f/2) (noise bandwidth = Nyquist), in counts σ·counts_per_g.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <random>

namespace calib::mock {

double noise_sigma_counts(double density_ug_rthz, double rate_hz, double counts_per_g) noexcept;

class NoiseSource {
 public:
  explicit NoiseSource(std::uint64_t seed) : rng_(seed) {}
  Eigen::Vector3d draw(const Eigen::Vector3d& sigma);
  double gaussian(double sigma) { return sigma * unit_(rng_); }

 private:
  std::mt19937_64 rng_;
  std::normal_distribution<double> unit_{0.0, 1.0};
};

}  // namespace calib::mock
