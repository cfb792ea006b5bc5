// SPDX-License-Identifier: MIT
// Shared helpers of the fits: calibrated directions, radial noise σ_r,i = √(dᵀ A Σ Aᵀ d / n)
// of r_i = ‖a_i‖ − g, and the whitening L (Lᵀ L = n Σ⁻¹, or with the floor (Σ/n + σ_p² M Mᵀ)⁻¹)
// of a pose mean.
#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>

#include "fit.hpp"

namespace calib::solver::detail {

int FitProblem::used_count() const {
  int n = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) n += use.empty() || use[i] ? 1 : 0;
  return n;
}

std::vector<Eigen::Vector3d> directions_from(const FitProblem& p, const Eigen::VectorXd& theta) {
  std::vector<Eigen::Vector3d> d;
  d.reserve(p.poses.size());
  for (std::size_t i = 0; i < p.poses.size(); ++i)
    d.push_back(apply_model(p.layout, theta, p.poses[i].mean, p.dtemp[i]).normalized());
  return d;
}

std::vector<double> radial_sigma(const FitProblem& p, const Eigen::VectorXd& theta, bool with_floor) {
  std::vector<double> s;
  s.reserve(p.poses.size());
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    const PoseWindow& w = p.poses[i];
    const Eigen::Vector3d a = apply_model(p.layout, theta, w.mean, p.dtemp[i]);
    const Eigen::Vector3d d = a.normalized();
    const Eigen::Matrix3d du = model_du(p.layout, theta, w.mean, p.dtemp[i]);
    const double var = (d.transpose() * du * p.cov[i] * du.transpose() * d).value() / w.n;
    s.push_back(std::sqrt(var + (with_floor ? p.floor_var : 0.0)));
  }
  return s;
}

Eigen::Matrix3d whitening(const Eigen::Matrix3d& cov, int n) {
  const Eigen::Matrix3d info = cov.inverse() * static_cast<double>(n);
  const Eigen::Matrix3d r = info.llt().matrixL();
  return r.transpose();
}

Eigen::Matrix3d pose_whitening(const FitProblem& p, std::size_t i) {
  const PoseWindow& w = p.poses[i];
  if (!(p.floor_var > 0.0) || p.floor_theta.size() != p.layout.size) return whitening(p.cov[i], w.n);
  const Eigen::Matrix3d m = model_du(p.layout, p.floor_theta, w.mean, p.dtemp[i]).inverse();
  const Eigen::Matrix3d total = p.cov[i] / static_cast<double>(w.n) + p.floor_var * m * m.transpose();
  const Eigen::Matrix3d l = total.inverse().llt().matrixL();
  return l.transpose();
}

}  // namespace calib::solver::detail
