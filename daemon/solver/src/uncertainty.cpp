// SPDX-License-Identifier: MIT
// Parameter uncertainty at the solution.
//  F = Fisher information of the pose means (crlb.hpp) at θ̂, with C_i = A_iΣ_iA_iᵀ/n_i + σ_p² I
//  (σ_p the REML error floor, error_floor.hpp): norm-only (directions as nuisance) for the
//  self-calibration methods, directions known for known/six-position. CRLB = F⁻¹ (the bound for
//  the same poses, noise and floor).
//  Covariance = F⁻¹ · s, s = χ²/ν when χ² (with the floor) still exceeds its 99 % quantile for ν
//  degrees of freedom, else 1; χ² = Σ r_i²/(σ_r,i² + σ_p²) (norm methods) or Σ e_iᵀ C_i⁻¹ e_i with
//  e_i = a_i − g d_i (known), ν = equations − parameters. With the floor estimated, χ² ≈ ν and s = 1;
//  the factor remains for fits without a floor (estimate_floor = false). It is never < 1.
//  error_floor_significant: the white-noise χ² (σ_p = 0) exceeds its 99 % quantile.
//  Predicted RMS(‖a‖ − g) from white noise alone: √(mean σ_r,i² · ν / equations).
//  predicted_error_mg: predicted_error.cpp.
#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "calib/solver/crlb.hpp"
#include "steps.hpp"

namespace calib::solver::detail {
namespace {

void fill_std(const ModelLayout& l, const Eigen::MatrixXd& cov, Eigen::Matrix3d& k_std, Eigen::Vector3d& b_std,
              Eigen::Vector3d& q_std, Eigen::Vector3d& btc_std, Eigen::Vector3d& stc_std) {
  const Eigen::VectorXd sd = cov.diagonal().cwiseMax(0.0).cwiseSqrt();
  k_std.setZero();
  int i = 0;
  for (auto [r, c] : l.k_entries()) k_std(r, c) = sd(i++);
  b_std = sd.segment<3>(l.b_offset);
  q_std = l.q_offset >= 0 ? Eigen::Vector3d(sd.segment<3>(l.q_offset)) : Eigen::Vector3d::Zero();
  btc_std = l.btc_offset >= 0 ? Eigen::Vector3d(sd.segment<3>(l.btc_offset)) : Eigen::Vector3d::Zero();
  stc_std = l.stc_offset >= 0 ? Eigen::Vector3d(sd.segment<3>(l.stc_offset)) : Eigen::Vector3d::Zero();
}

}  // namespace

void attach_uncertainty(const FitProblem& p, const FitOutput& fit, bool known_directions, CalibrationResult& r) {
  const ModelLayout& l = p.layout;
  std::vector<bool> use(p.poses.size(), true);
  for (std::size_t i = 0; i < p.poses.size(); ++i) use[i] = (p.use.empty() || p.use[i]) && !fit.outlier[i];
  FisherInput in;
  in.layout = &l;
  in.theta = fit.theta;
  in.poses = p.poses;
  in.sample_cov = p.cov;
  in.directions = fit.directions;
  in.dtemp = p.dtemp;
  in.known_directions = known_directions;
  in.use = use;
  in.floor_var = p.floor_var;
  const Eigen::MatrixXd f = fisher_information(in);
  r.condition_number = normalised_condition(f);

  int used = 0;
  double chi2 = 0.0;
  double chi2_noise = 0.0;
  double sigma2_sum = 0.0;
  const std::vector<double> sigma = radial_sigma(p, fit.theta);
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!use[i]) continue;
    ++used;
    sigma2_sum += sigma[i] * sigma[i];
    const Eigen::Vector3d a = apply_model(l, fit.theta, p.poses[i].mean, p.dtemp[i]);
    if (known_directions) {
      const Eigen::Vector3d e = a - p.g_mps2 * fit.directions[i];
      const Eigen::Matrix3d du = model_du(l, fit.theta, p.poses[i].mean, p.dtemp[i]);
      const Eigen::Matrix3d c = du * p.cov[i] * du.transpose() / p.poses[i].n;
      chi2_noise += e.dot(c.ldlt().solve(e));
      const Eigen::Matrix3d ct = c + p.floor_var * Eigen::Matrix3d::Identity();
      chi2 += e.dot(ct.ldlt().solve(e));
    } else {
      const double r2 = std::pow(a.norm() - p.g_mps2, 2);
      chi2_noise += r2 / (sigma[i] * sigma[i]);
      chi2 += r2 / (sigma[i] * sigma[i] + p.floor_var);
    }
  }
  const int equations = known_directions ? 3 * used : used;
  r.redundancy = equations - l.size;
  // Inflate only when the fit fails the χ² test at 1 % (Wilson–Hilferty quantile), so that
  // consistent data keep the noise-based covariance instead of a randomly inflated one.
  r.chi2_scale = 1.0;
  r.error_floor_significant = false;
  if (r.redundancy > 0) {
    const double nu = r.redundancy;
    const double c = 2.0 / (9.0 * nu);
    const double q99 = nu * std::pow(1.0 - c + 2.326 * std::sqrt(c), 3.0);
    if (chi2 > q99) r.chi2_scale = chi2 / nu;
    r.error_floor_significant = chi2_noise > q99;
  }
  r.error_floor_mg = std::sqrt(p.floor_var) / kMgMps2;
  r.predicted_rms_mps2 = used > 0 ? std::sqrt(sigma2_sum / used * std::max(0, r.redundancy) / equations) : 0.0;

  Eigen::MatrixXd crlb;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (invert_spd(f, crlb)) {
    r.covariance = crlb * r.chi2_scale;
    fill_std(l, crlb, r.matrix_crlb, r.bias_crlb, r.quadratic_crlb, r.bias_tc_crlb, r.scale_tc_crlb);
    fill_std(l, r.covariance, r.matrix_std, r.bias_std, r.quadratic_std, r.bias_tc_std, r.scale_tc_std);
    const WorstDirection w = worst_direction_error(l, fit.theta, r.covariance, p.floor_var, p.g_mps2);
    r.predicted_error_mg = w.error_mps2 / kMgMps2;
    r.predicted_error_direction = w.direction;
  } else {
    r.predicted_error_mg = nan;
    r.covariance = Eigen::MatrixXd::Constant(l.size, l.size, nan);
    r.matrix_std.setConstant(nan);
    r.bias_std.setConstant(nan);
    r.matrix_crlb.setConstant(nan);
    r.bias_crlb.setConstant(nan);
  }
}

}  // namespace calib::solver::detail
