// SPDX-License-Identifier: MIT
// verify_calibration (see verify.hpp): the calibration's model applied to new pose means.
#include "calib/solver/verify.hpp"

#include <fmt/format.h>

#include <cmath>

#include "calib/solver/model.hpp"

namespace calib::solver {

Result<Verification> verify_calibration(const CalibrationResult& cal, std::span<const PoseWindow> poses, double g_mps2,
                                        double tolerance_mg) {
  if (poses.empty()) return fail(ErrorCode::kInsufficientData, "no poses to verify against");
  if (!cal.matrix.allFinite() || !cal.bias.allFinite())
    return fail(ErrorCode::kInvalidArgument, "the calibration has non-finite values");
  const ModelLayout l = ModelLayout::make(cal.has_quadratic ? Model::kM12q : Model::kM12, cal.has_temperature);
  Eigen::VectorXd theta = l.pack(cal.matrix, cal.bias);
  if (l.q_offset >= 0) theta.segment<3>(l.q_offset) = cal.quadratic;
  if (l.btc_offset >= 0) {
    theta.segment<3>(l.btc_offset) = cal.bias_tc;
    theta.segment<3>(l.stc_offset) = cal.scale_tc;
  }
  Verification v;
  double ss = 0.0;
  std::string worst;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const PoseWindow& p = poses[i];
    const double dt = cal.has_temperature && std::isfinite(p.temp_c) ? p.temp_c - cal.ref_temp_c : 0.0;
    const Eigen::Vector3d a = apply_model(l, theta, p.mean, dt);
    const double e = (a.norm() - g_mps2) / kMgMps2;
    const Eigen::Matrix3d du = model_du(l, theta, p.mean, dt);
    const Eigen::Vector3d d = a.normalized();
    const double sigma_mg =
        p.n > 0 ? std::sqrt(std::max(0.0, (d.transpose() * du * p.cov * du.transpose() * d).value() / p.n)) / kMgMps2
                : 0.0;
    const double allowed = tolerance_mg + 3.0 * sigma_mg;
    v.allowed_mg = std::max(v.allowed_mg, allowed);
    v.error_mg.push_back(e);
    ss += e * e;
    if (std::abs(e) > v.max_abs_mg) v.max_abs_mg = std::abs(e);
    if (!(std::abs(e) <= allowed)) worst += fmt::format("{}pose {} {:+.3g} mg", worst.empty() ? "" : ", ", i, e);
  }
  v.rms_mg = std::sqrt(ss / static_cast<double>(poses.size()));
  if (!worst.empty())
    v.reasons.push_back({"calibration_mismatch",
                         fmt::format("the calibration does not fit these poses: {} (allowed {:.3g} mg); recalibrate",
                                     worst, tolerance_mg)});
  v.accepted = v.reasons.empty();
  return v;
}

}  // namespace calib::solver
