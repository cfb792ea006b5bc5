// SPDX-License-Identifier: MIT
// Quantisation, saturation and noise of the simulated sensor (see sensor.hpp).
#include "sensor.hpp"

#include <algorithm>
#include <cmath>

namespace calib::mock {

std::int32_t quantise_saturate(double counts, double range_g, double counts_per_g) noexcept {
  const double hi = std::floor(range_g * counts_per_g) - 1.0;
  const double lo = -std::floor(range_g * counts_per_g);
  if (!std::isfinite(counts)) return counts < 0 ? static_cast<std::int32_t>(lo) : static_cast<std::int32_t>(hi);
  const double r = std::nearbyint(counts);
  return static_cast<std::int32_t>(r > hi ? hi : r < lo ? lo : r);
}

RawReading Sensor::read(const Eigen::Vector3d& a_mps2, const Eigen::Vector3d& omega_dps, double temp_c) {
  RawReading out;
  const Eigen::Vector3d u = expected_counts(truth_, matrix_inverse_, a_mps2, temp_c) + noise_.draw(truth_.noise_counts);
  for (int i = 0; i < 3; ++i) {
    out.accel[static_cast<std::size_t>(i)] = quantise_saturate(u[i], config_.range_g, config_.counts_per_g);
    const double gyro_counts =
        omega_dps[i] * config_.gyro_counts_per_dps + noise_.gaussian(0.05 * config_.gyro_counts_per_dps);
    out.gyro[static_cast<std::size_t>(i)] =
        quantise_saturate(gyro_counts, config_.gyro_range_dps, config_.gyro_counts_per_dps);
  }
  out.temp_centi_c = static_cast<std::int16_t>(std::lround(std::clamp(temp_c, -300.0, 300.0) * 100.0));
  return out;
}

}  // namespace calib::mock
