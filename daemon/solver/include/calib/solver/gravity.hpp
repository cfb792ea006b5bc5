// SPDX-License-Identifier: MIT
// Local gravity: WGS-84 normal gravity on the ellipsoid (Somigliana closed form) with the
// second-order free-air correction for height above the ellipsoid:
//   γ(φ) = γe (1 + k sin²φ) / √(1 − e² sin²φ)
//   γ(φ, h) = γ(φ) [1 − 2/a (1 + f + m − 2 f sin²φ) h + 3 h²/a²]
#pragma once

#include "calib/result.hpp"

namespace calib::solver {

inline constexpr double kStandardGravityMps2 = 9.80665;

// latitude in degrees [−90, 90], height in metres above the ellipsoid [−1000, 20000].
Result<double> wgs84_gravity_mps2(double latitude_deg, double height_m);

}  // namespace calib::solver
