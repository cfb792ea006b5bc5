// SPDX-License-Identifier: MIT
// The verification verdict (see verification.hpp).
#include "calib/flash/verification.hpp"

#include <algorithm>
#include <cmath>

namespace calib::flash {
namespace {
double finite_or_zero(double v) {
  return std::isfinite(v) ? v : 0.0;
}
}  // namespace

VerifyCheck check_verification(const Eigen::Vector3d& mean_mps2, const Eigen::Matrix3d& cov_mps2, int n,
                               const solver::CalibrationResult& r, double k) {
  VerifyCheck v;
  v.n = n;
  v.norm_mps2 = mean_mps2.norm();
  v.error_mps2 = v.norm_mps2 - r.g_mps2;
  const Eigen::Vector3d dir = v.norm_mps2 > 0 ? Eigen::Vector3d(mean_mps2 / v.norm_mps2) : Eigen::Vector3d::UnitZ();
  const double var_n = std::max(0.0, finite_or_zero(dir.dot(cov_mps2 * dir)));
  // Norm error implied by the parameters' 1σ: relative scale error times g plus the bias
  // error mapped through K (largest axis, conservative).
  double rel_scale = 0.0;
  double bias_mps2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double kii = std::abs(r.matrix(i, i));
    if (kii > 0) rel_scale = std::max(rel_scale, finite_or_zero(r.matrix_std(i, i) / kii));
    bias_mps2 = std::max(bias_mps2, finite_or_zero(kii * r.bias_std[i]));
  }
  const double sigma_param = std::hypot(rel_scale * r.g_mps2, bias_mps2);
  const double rms_fit = finite_or_zero(r.rms_norm_error_after);
  v.tolerance_mps2 =
      k * std::sqrt(var_n / std::max(1, n) + rms_fit * rms_fit + sigma_param * sigma_param) + 1e-5 * r.g_mps2;
  v.passed = n > 0 && std::isfinite(v.error_mps2) && std::abs(v.error_mps2) <= v.tolerance_mps2;
  return v;
}

}  // namespace calib::flash
