// SPDX-License-Identifier: MIT
// Predicted error of the calibrated output, the figure the verdict compares with the operator's
// tolerance. For a true specific force g·d (any direction d on the sphere) the raw reading is
// u_d = K⁻¹ g d + b (quadratic and temperature terms neglected for locating u_d), and the error of
// a = K(u_d − b) … has covariance  J(u_d) Cov Jᵀ(u_d) + σ_p² I  (parameter uncertainty plus the
// per-pose floor, which the model does not remove). Reported: √ of its largest eigenvalue,
// maximised over 256 directions (a Fibonacci sphere) — the 1σ error of the worst component in
// the worst orientation.
#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <numbers>

#include "calib/solver/crlb.hpp"
#include "steps.hpp"

namespace calib::solver::detail {

WorstDirection worst_direction_error(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::MatrixXd& cov,
                                     double floor_var, double g_mps2) {
  const auto none = [] { return WorstDirection{std::numeric_limits<double>::quiet_NaN(), Eigen::Vector3d::Zero()}; };
  if (cov.rows() != l.size || !cov.allFinite() || !theta.allFinite()) return none();
  const Eigen::Matrix3d k = k_matrix(l, theta.data());
  if (!(std::abs(k.determinant()) > 0.0)) return none();
  const Eigen::Matrix3d m = k.inverse();
  const Eigen::Vector3d b = theta.segment<3>(l.b_offset);
  constexpr int kDirections = 256;
  const double golden = std::numbers::pi * (3.0 - std::sqrt(5.0));
  WorstDirection worst;
  for (int i = 0; i < kDirections; ++i) {
    const double z = 1.0 - 2.0 * (i + 0.5) / kDirections;
    const double r = std::sqrt(1.0 - z * z);
    const Eigen::Vector3d d(r * std::cos(golden * i), r * std::sin(golden * i), z);
    const Eigen::Vector3d u = m * (g_mps2 * d) + b;
    const Eigen::MatrixXd j = jacobian_theta(l, theta, u, 0.0);
    const Eigen::Matrix3d s = j * cov * j.transpose() + floor_var * Eigen::Matrix3d::Identity();
    Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s, Eigen::EigenvaluesOnly);
    if (es.eigenvalues().maxCoeff() > worst.error_mps2) worst = {es.eigenvalues().maxCoeff(), d};
  }
  worst.error_mps2 = std::sqrt(worst.error_mps2);
  return worst;
}

}  // namespace calib::solver::detail
