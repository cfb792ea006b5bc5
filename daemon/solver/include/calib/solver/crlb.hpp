// SPDX-License-Identifier: MIT
// Fisher information and Cramér–Rao bound of the pose-mean model.
//
// Each pose mean ū_i ~ N(μ_i, Σ_i/n_i) with a(θ, μ_i) = g d_i. Linearising,
// e_i = a(θ, ū_i) − g d_i has covariance C_i = A_i Σ_i A_iᵀ / n_i + σ_p² I, A_i = ∂a/∂u, σ_p the
// per-pose error floor (0 = white noise only).
//  * directions known:   F = Σ J_iᵀ C_i⁻¹ J_i,            J_i = ∂a_i/∂θ
//  * directions unknown (nuisance unit vectors, marginalised by Schur complement):
//                        F = Σ ∇r_i ∇r_iᵀ / (d_iᵀ C_i d_i), r_i = ‖a_i‖ − g
// (the Schur complement of the direction block reduces C_i⁻¹ to d dᵀ/(dᵀ C d)). The CRLB is F⁻¹.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "calib/solver/model.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver {

struct FisherInput {
  const ModelLayout* layout = nullptr;
  Eigen::VectorXd theta;
  std::span<const PoseWindow> poses;
  std::vector<Eigen::Matrix3d> sample_cov;  // per-sample covariance Σ_i (regularised)
  std::vector<Eigen::Vector3d> directions;  // d_i (unit); used when known_directions
  std::vector<double> dtemp;                // T_i − T0
  bool known_directions = false;
  std::vector<bool> use;   // false = pose excluded (outlier); empty = all
  double floor_var = 0.0;  // per-pose floor σ_p², (m/s²)², added to every C_i as σ_p² I
};

Eigen::MatrixXd fisher_information(const FisherInput& in);
// ∂a/∂θ (3 × P) at raw reading u (forward-mode Jets).
Eigen::MatrixXd jacobian_theta(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::Vector3d& u,
                               double dtemp);
// Condition number of the column-normalised Fisher information, square-rooted (= that of the
// normalised weighted Jacobian). Infinity when singular.
double normalised_condition(const Eigen::MatrixXd& fisher);
// Inverse via a symmetric eigen-decomposition; returns false when not positive definite.
bool invert_spd(const Eigen::MatrixXd& m, Eigen::MatrixXd& inverse);

}  // namespace calib::solver
