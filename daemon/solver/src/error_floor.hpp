// SPDX-License-Identifier: MIT
// The per-pose error floor and the outlier statistics, on the fit linearised at its solution.
//
// Model of each used pose i (k = 1 equation for the norm methods, 3 with known directions):
//   y_i = X_i δθ + ε_i,   ε_i ~ N(0, N_i + σ_p² I_k)
// y_i the residual at the fit (‖a_i‖ − g, or a_i − g d_i), X_i its derivative in θ, N_i the
// white-noise covariance of the residual (σ_r,i², or A_i Σ_i A_iᵀ/n_i) and σ_p² the variance of a
// systematic error every pose carries whatever its length (bias instability, nonlinearity, the
// fixture's or the hand's own error): it does not average away with more samples.
// σ_p² is the REML estimate (restricted maximum likelihood: the likelihood of the residuals with
// θ integrated out, so the P fitted parameters do not bias it low):
//   min over t ≥ 0 of  log|V| + log|Xᵀ V⁻¹ X| + yᵀ P y,  V = N + t I,  P = V⁻¹ − V⁻¹X(XᵀV⁻¹X)⁻¹XᵀV⁻¹.
// Outliers: the externally studentised statistic q_i = ỹ_iᵀ (I − H_ii)⁻¹ ỹ_i (whitened residual,
// H the hat matrix; q_i ~ χ²_k), with a robust floor chosen so that the median q_i equals the χ²_k
// median: one bad pose cannot hide itself by inflating the floor.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "fit.hpp"

namespace calib::solver::detail {

struct ResidualSystem {
  int block = 1;                       // equations per pose (1 norm, 3 known directions)
  std::vector<std::size_t> pose;       // pose index of each block
  std::vector<Eigen::VectorXd> y;      // residual per block
  std::vector<Eigen::MatrixXd> x;      // ∂residual/∂θ per block (block × P)
  std::vector<Eigen::MatrixXd> noise;  // white-noise covariance per block (block × block)
};

// The linearised residuals of the poses with use[i] (all when empty).
ResidualSystem residual_system(const FitProblem& p, const FitOutput& fit, bool known_directions,
                               const std::vector<bool>& use);
// REML estimate of σ_p² (≥ 0), (m/s²)².
double reml_floor_var(const ResidualSystem& s);
// q_i per block at floor t (NaN where a pose has leverage 1).
std::vector<double> studentised_statistics(const ResidualSystem& s, double t);
// The floor at which the median of q_i equals the χ²_k median (0 when it already does at 0).
double robust_floor_var(const ResidualSystem& s);
// χ²_k quantile used to flag an outlier pose (k = 1 or 3, tail probability 1e-6).
double outlier_bound(int block);

}  // namespace calib::solver::detail
