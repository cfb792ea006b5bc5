// Parameter uncertainty at the solution.
//  F = Fisher information of the pose means (crlb.hpp) at θ̂: norm-only (directions as
//  nuisance) for the self-calibration methods, directions known for known/six-position.
//  CRLB = F⁻¹ (the bound for the same poses and noise).
//  Covariance = F⁻¹ · s, s = χ²/ν when χ² exceeds its 99 % quantile for ν degrees of freedom,
//  else 1; χ² = Σ r_i²/σ_r,i² (norm methods) or Σ e_iᵀ C_i⁻¹ e_i with
//  e_i = a_i − g d_i (known), ν = equations − parameters: when the residuals exceed what the
//  measured noise explains (real data: drift, model error), the covariance is inflated by the
//  reduced χ²; it is never shrunk below the noise bound.
//  Predicted RMS(‖a‖ − g) from noise alone: √(mean σ_r,i² · ν / equations).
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
  for (std::size_t i = 0; i < p.poses.size(); ++i)
    use[i] = (p.use.empty() || p.use[i]) && !fit.outlier[i];
  FisherInput in;
  in.layout = &l;
  in.theta = fit.theta;
  in.poses = p.poses;
  in.sample_cov = p.cov;
  in.directions = fit.directions;
  in.dtemp = p.dtemp;
  in.known_directions = known_directions;
  in.use = use;
  const Eigen::MatrixXd f = fisher_information(in);
  r.condition_number = normalised_condition(f);

  int used = 0;
  double chi2 = 0.0;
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
      chi2 += e.dot(c.ldlt().solve(e));
    } else {
      const double z = (a.norm() - p.g_mps2) / sigma[i];
      chi2 += z * z;
    }
  }
  const int equations = known_directions ? 3 * used : used;
  r.redundancy = equations - l.size;
  // Inflate only when the fit fails the χ² test at 1 % (Wilson–Hilferty quantile), so that
  // consistent data keep the noise-based covariance instead of a randomly inflated one.
  r.chi2_scale = 1.0;
  if (r.redundancy > 0) {
    const double nu = r.redundancy;
    const double c = 2.0 / (9.0 * nu);
    const double q99 = nu * std::pow(1.0 - c + 2.326 * std::sqrt(c), 3.0);
    if (chi2 > q99) r.chi2_scale = chi2 / nu;
  }
  r.predicted_rms_mps2 =
      used > 0 ? std::sqrt(sigma2_sum / used * std::max(0, r.redundancy) / equations) : 0.0;

  Eigen::MatrixXd crlb;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (invert_spd(f, crlb)) {
    r.covariance = crlb * r.chi2_scale;
    fill_std(l, crlb, r.matrix_crlb, r.bias_crlb, r.quadratic_crlb, r.bias_tc_crlb, r.scale_tc_crlb);
    fill_std(l, r.covariance, r.matrix_std, r.bias_std, r.quadratic_std, r.bias_tc_std, r.scale_tc_std);
  } else {
    r.covariance = Eigen::MatrixXd::Constant(l.size, l.size, nan);
    r.matrix_std.setConstant(nan);
    r.bias_std.setConstant(nan);
    r.matrix_crlb.setConstant(nan);
    r.bias_crlb.setConstant(nan);
  }
}

}  // namespace calib::solver::detail
