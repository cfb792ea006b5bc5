// SPDX-License-Identifier: MIT
// Fisher information of the pose-mean model (see crlb.hpp):
//   known directions:  F = Σ J_iᵀ C_i⁻¹ J_i,   unknown: F = Σ ∇r_i ∇r_iᵀ / (d_iᵀ C_i d_i)
// with J_i = ∂a_i/∂θ (closed form, apply_model_jacobian), C_i = A_i Σ_i A_iᵀ / n_i + σ_p² I, A_i = ∂a/∂u.
#include "calib/solver/crlb.hpp"

#include <Eigen/Eigenvalues>
#include <limits>

namespace calib::solver {
Eigen::MatrixXd jacobian_theta(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::Vector3d& u,
                               double dtemp) {
  ModelJacobian j;
  (void)apply_model_jacobian(l, theta.data(), u, dtemp, j);
  return j;
}

Eigen::MatrixXd fisher_information(const FisherInput& in) {
  const ModelLayout& l = *in.layout;
  Eigen::MatrixXd f = Eigen::MatrixXd::Zero(l.size, l.size);
  for (std::size_t i = 0; i < in.poses.size(); ++i) {
    if (!in.use.empty() && !in.use[i]) continue;
    const PoseWindow& p = in.poses[i];
    const double dt = in.dtemp.empty() ? 0.0 : in.dtemp[i];
    const Eigen::MatrixXd j = jacobian_theta(l, in.theta, p.mean, dt);
    const Eigen::Matrix3d a_du = model_du(l, in.theta, p.mean, dt);
    const Eigen::Matrix3d c = a_du * in.sample_cov[i] * a_du.transpose() / static_cast<double>(p.n) +
                              in.floor_var * Eigen::Matrix3d::Identity();
    if (in.known_directions) {
      f += j.transpose() * c.ldlt().solve(j);
    } else {
      const Eigen::Vector3d a = apply_model(l, in.theta, p.mean, dt);
      const Eigen::Vector3d d = a.normalized();
      const Eigen::RowVectorXd grad = d.transpose() * j;
      f += grad.transpose() * grad / (d.transpose() * c * d).value();
    }
  }
  return f;
}

bool invert_spd(const Eigen::MatrixXd& m, Eigen::MatrixXd& inverse) {
  if (m.rows() == 0 || !m.allFinite()) return false;
  const Eigen::VectorXd scale = m.diagonal().cwiseAbs().cwiseSqrt();
  if ((scale.array() <= 0.0).any()) return false;
  const Eigen::VectorXd inv_scale = scale.cwiseInverse();
  const Eigen::MatrixXd normalised = inv_scale.asDiagonal() * m * inv_scale.asDiagonal();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(normalised);
  if (es.info() != Eigen::Success) return false;
  const Eigen::VectorXd ev = es.eigenvalues();
  if (ev.minCoeff() <= ev.maxCoeff() * 1e-14 || ev.minCoeff() <= 0.0) return false;
  const Eigen::MatrixXd inv_n = es.eigenvectors() * ev.cwiseInverse().asDiagonal() * es.eigenvectors().transpose();
  inverse = inv_scale.asDiagonal() * inv_n * inv_scale.asDiagonal();
  return true;
}

double normalised_condition(const Eigen::MatrixXd& fisher) {
  if (fisher.rows() == 0 || !fisher.allFinite()) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXd scale = fisher.diagonal().cwiseAbs().cwiseSqrt();
  if ((scale.array() <= 0.0).any()) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXd inv = scale.cwiseInverse();
  Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> es(inv.asDiagonal() * fisher * inv.asDiagonal(),
                                                    Eigen::EigenvaluesOnly);
  const double lo = es.eigenvalues().minCoeff();
  const double hi = es.eigenvalues().maxCoeff();
  if (lo <= 0.0) return std::numeric_limits<double>::infinity();
  return std::sqrt(hi / lo);
}

}  // namespace calib::solver
