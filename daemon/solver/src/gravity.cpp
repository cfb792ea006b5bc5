// SPDX-License-Identifier: MIT
// WGS-84 normal gravity (Somigliana) with the second-order free-air height correction:
//   γ(φ) = γe (1 + k sin²φ)/√(1 − e² sin²φ),  γ(φ,h) = γ(φ)[1 − 2/a (1 + f + m − 2f sin²φ) h + 3h²/a²]
#include "calib/solver/gravity.hpp"

#include <cmath>
#include <numbers>
#include <string>

namespace calib::solver {
namespace {
constexpr double kGammaEquatorMps2 = 9.7803253359;
constexpr double kSomiglianaK = 0.00193185265241;
constexpr double kEccentricitySq = 0.00669437999013;
constexpr double kSemiMajorM = 6378137.0;
constexpr double kFlattening = 1.0 / 298.257223563;
constexpr double kGravityRatioM = 0.00344978600308;  // ω²a²b/GM
}  // namespace

Result<double> wgs84_gravity_mps2(double latitude_deg, double height_m) {
  if (!std::isfinite(latitude_deg) || latitude_deg < -90.0 || latitude_deg > 90.0)
    return fail(ErrorCode::kInvalidArgument, "latitude must be within [-90, 90] degrees");
  if (!std::isfinite(height_m) || height_m < -1000.0 || height_m > 20000.0)
    return fail(ErrorCode::kInvalidArgument, "height must be within [-1000, 20000] m");
  const double s = std::sin(latitude_deg * std::numbers::pi / 180.0);
  const double s2 = s * s;
  const double gamma = kGammaEquatorMps2 * (1.0 + kSomiglianaK * s2) / std::sqrt(1.0 - kEccentricitySq * s2);
  const double h = height_m;
  const double corr = 1.0 - 2.0 / kSemiMajorM * (1.0 + kFlattening + kGravityRatioM - 2.0 * kFlattening * s2) * h +
                      3.0 * h * h / (kSemiMajorM * kSemiMajorM);
  return gamma * corr;
}

}  // namespace calib::solver
