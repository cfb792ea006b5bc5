// SPDX-License-Identifier: MIT
// Internal steps of solve() besides the fits: input validation, uncertainty, acceptance.
#pragma once

#include <span>

#include "calib/result.hpp"
#include "calib/solver/types.hpp"
#include "fit.hpp"

namespace calib::solver::detail {

// Finite values, n > 0, a valid model/method pair and enough poses for it.
Result<void> validate_inputs(std::span<const PoseWindow> poses, const SolveOptions& opt);
// Poses a method needs for a model: P for the norm methods, 6 for six-position, max(4, ⌈P/3⌉) for known.
int poses_needed(Method method, const ModelLayout& layout);
// Per-sample covariance with the quantisation floor (1/12 step²) or a tiny relative floor.
Eigen::Matrix3d regularised_cov(const PoseWindow& w, double quantum_units);
// Spread of the pose directions: smallest eigenvalue of (1/N) Σ d dᵀ (≥ 1/3 ideal, 0 = coplanar).
double direction_spread(const std::vector<Eigen::Vector3d>& dirs, const std::vector<bool>& use);
// Flatness of the raw pose means, before any fit: smallest over largest eigenvalue of their
// scatter about the centroid (unitless; 0.5–0.9 for poses around all axes, 0.01–0.03 when every
// pose is within 20–30° of one direction: the means then lie nearly in a plane and no fit can
// tell an axis' scale from its offset). 1 when all means are equal (the fits report that).
double pose_mean_flatness(std::span<const PoseWindow> poses);
// Below this flatness validate_inputs refuses the self-calibration methods (kInsufficientData):
// in simulations every such design (caps up to 50°) was rejected or failed anyway, while the
// real recordings (Xsens 0.53, MPU-6050 0.79) and the standard plans (0.9) are far above it.
inline constexpr double kMinPoseMeanFlatness = 0.04;

// One fit of opt.method; `start` (optional) replaces the ellipsoid start of iterative methods.
// `dirs`: known orientations (known, six-position), ignored by the other methods.
Result<FitOutput> run_method(const FitProblem& p, const SolveOptions& opt, const std::vector<Eigen::Vector3d>& dirs,
                             const Eigen::VectorXd* start);
// Leave-one-pose-out RMS of ‖a‖ − g (NaN when not possible).
double leave_one_pose_out(const FitProblem& p, const SolveOptions& opt, const std::vector<Eigen::Vector3d>& dirs,
                          const FitOutput& fit);

// Fills covariance, 1σ, CRLB, condition, χ² scale, predicted RMS, redundancy, the error floor and
// the predicted output error (p.floor_var is the floor already estimated).
void attach_uncertainty(const FitProblem& p, const FitOutput& fit, bool known_directions, CalibrationResult& r);
// Worst-direction 1σ error of the calibrated output at |a| = g, m/s², and that direction
// (predicted_error.cpp); NaN and zero when the covariance or K is unusable.
struct WorstDirection {
  double error_mps2 = 0.0;
  Eigen::Vector3d direction = Eigen::Vector3d::Zero();
};
WorstDirection worst_direction_error(const ModelLayout& l, const Eigen::VectorXd& theta, const Eigen::MatrixXd& cov,
                                     double floor_var, double g_mps2);

// Verdict and reasons (reads the already-filled result).
// `use`: poses the fit used (empty = all); coverage counts those only.
void attach_verdict(std::span<const PoseWindow> poses, const SolveOptions& opt,
                    const std::vector<Eigen::Vector3d>& dirs, const std::vector<bool>& use, CalibrationResult& r);

// When the residuals exceed the white noise: refit the richer models and warn with the one whose
// leave-one-pose-out error is lowest (model_advice.cpp).
void attach_model_advice(std::span<const PoseWindow> poses, const SolveOptions& opt, CalibrationResult& r);
// The non-orthogonality (0 xy, 1 xz, 2 yz) whose 1σ alone, as an output error at 1 g (g·sin σ),
// exceeds the tolerance — the poses do not determine it — or -1 (acceptance.cpp).
int undetermined_misalignment(const CalibrationResult& r, double tolerance_mg);
// A result rejected for predicted_error_high because a misalignment is undetermined: m6 (no
// misalignment terms) is solved on the same poses and its verdict appended to the reason, so the
// operator learns whether the simpler model is usable as it stands (model_advice.cpp).
void attach_simpler_model(std::span<const PoseWindow> poses, const SolveOptions& opt, CalibrationResult& r);

}  // namespace calib::solver::detail
