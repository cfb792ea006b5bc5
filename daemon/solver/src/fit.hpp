// SPDX-License-Identifier: MIT
// Internal interface between solve() and the individual fitting methods.
// Every fit works on the same problem: pose means ū_i with regularised covariances Σ_i,
// model a = K(T)·(ũ + q∘ũ²), ũ = u − b(T) (model.hpp), gravity magnitude g.
#pragma once

#include <Eigen/Core>
#include <span>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/model.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver::detail {

struct FitProblem {
  ModelLayout layout;
  std::span<const PoseWindow> poses;
  std::vector<Eigen::Matrix3d> cov;  // regularised per-sample covariance
  std::vector<double> dtemp;         // T_i − T0 (zeros without +t)
  std::vector<bool> use;             // false = pose left out (leave-one-out)
  double g_mps2 = 9.80665;
  bool robust = false;
  int max_iterations = 100;  // Ceres LM iterations per fit
  // Per-pose error floor σ_p² in (m/s²)², per axis of the calibrated output a (error_floor.hpp):
  // every pose mean carries, besides its white noise Σ_i/n_i, an isotropic systematic error of
  // this variance. 0 = white noise only (the count-weighted estimator).
  double floor_var = 0.0;
  Eigen::VectorXd floor_theta;  // θ at which the floor is mapped into input units (mle, known)

  int used_count() const;
};

struct FitOutput {
  Eigen::VectorXd theta;
  std::vector<Eigen::Vector3d> directions;  // unit gravity direction per pose (all poses)
  std::vector<bool> outlier;                // flagged by the robust loss
  int iterations = 0;
  bool converged = true;  // false: Ceres stopped at its iteration limit
};

// Closed-form algebraic ellipsoid fit of the used pose means: m9 (general quadric, K
// lower-triangular) or, with `diagonal`, m6 (axis-aligned). Returns θ in `layout`, with q and
// temperature terms zero.
Result<Eigen::VectorXd> fit_ellipsoid(const FitProblem& p, bool diagonal);
// Linear GLS in M = K⁻¹ and b on ū_i = b + M g d_i (d known), then Ceres refinement for the
// quadratic and +t terms.
Result<FitOutput> fit_known(const FitProblem& p, const std::vector<Eigen::Vector3d>& dirs);
// IEEE-1293-style six-position closed form (m6 or m12) from the poses nearest ±x, ±y, ±z.
Result<FitOutput> fit_six_position(const FitProblem& p, const std::vector<Eigen::Vector3d>& dirs);
// Ceres LM on Σ w_i²(‖a_i‖ − g)², w_i = 1/σ_r,i, from theta0; optional Cauchy loss.
Result<FitOutput> fit_autocal(const FitProblem& p, const Eigen::VectorXd& theta0);
// Ceres LM with one unit-vector nuisance direction per pose (SphereManifold<3>).
Result<FitOutput> fit_mle(const FitProblem& p, const Eigen::VectorXd& theta0);
// The mle residual with the directions held at `dirs` (known orientations, nonlinear terms).
Result<FitOutput> refine_known(const FitProblem& p, const Eigen::VectorXd& theta0,
                               const std::vector<Eigen::Vector3d>& dirs);

// Directions g_i/‖g_i‖ of the calibrated pose means under θ.
std::vector<Eigen::Vector3d> directions_from(const FitProblem& p, const Eigen::VectorXd& theta);
// σ of ‖a_i‖ − g from the pose-mean noise: √(dᵀ A Σ Aᵀ d / n), plus the floor σ_p² when `with_floor`.
std::vector<double> radial_sigma(const FitProblem& p, const Eigen::VectorXd& theta, bool with_floor = false);
// Whitening L_i with L_iᵀ L_i = n_i Σ_i⁻¹.
Eigen::Matrix3d whitening(const Eigen::Matrix3d& cov, int n);
// Whitening of pose i's mean including the floor: (Σ_i/n_i + σ_p² M Mᵀ)⁻¹ = Lᵀ L,
// M = (∂a/∂u)⁻¹ at p.floor_theta (input units per m/s²).
Eigen::Matrix3d pose_whitening(const FitProblem& p, std::size_t i);

}  // namespace calib::solver::detail
