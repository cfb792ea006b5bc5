// SPDX-License-Identifier: MIT
// White noise source and density→σ conversion (see noise.hpp).
#include "noise.hpp"

#include <cmath>

namespace calib::mock {

double noise_sigma_counts(double density_ug_rthz, double rate_hz, double counts_per_g) noexcept {
  return density_ug_rthz * 1e-6 * std::sqrt(rate_hz / 2.0) * counts_per_g;
}

Eigen::Vector3d NoiseSource::draw(const Eigen::Vector3d& sigma) {
  return {gaussian(sigma.x()), gaussian(sigma.y()), gaussian(sigma.z())};
}

}  // namespace calib::mock
