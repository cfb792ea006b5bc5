// SPDX-License-Identifier: MIT
// Iterative fits with Ceres Levenberg–Marquardt.
//  * autocal: min_θ Σ_i ρ(w_i² (‖a_i(θ)‖ − g)²), w_i = 1/√(σ_r,i² + σ_p²) (radial noise of pose i
//    at the start point plus the per-pose floor), ρ = identity or Cauchy; with the robust loss, poses whose normalised
//    residual exceeds 5 robust σ are flagged as outliers.
//  * mle: unknowns θ and a unit vector d_i per pose (SphereManifold<3>); residual
//    L_i (ũ_i + q∘ũ_i² − K(T_i)⁻¹ g d_i), L_iᵀ L_i = (Σ_i/n_i + σ_p² M Mᵀ)⁻¹ (the (1 + 2qũ) factor of the
//    noise propagation is neglected: q ũ ≪ 1).
//  * known refinement: the mle residual with d_i held constant.
// Inputs are validated by solve() before any Ceres problem is built.
#include <ceres/ceres.h>

#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "fit.hpp"

namespace calib::solver::detail {
namespace {

constexpr int kStride = 4;

struct NormResidual {
  const ModelLayout* layout;
  Eigen::Vector3d u;
  double dtemp;
  double g;
  double weight;
  template <typename T>
  bool operator()(T const* const* params, T* residual) const {
    const Eigen::Matrix<T, 3, 1> a = apply_model<T>(*layout, params[0], u, dtemp);
    residual[0] = T(weight) * (a.norm() - T(g));
    return true;
  }
};

struct DirectionResidual {
  const ModelLayout* layout;
  Eigen::Vector3d u;
  double dtemp;
  double g;
  Eigen::Matrix3d w;
  template <typename T>
  bool operator()(T const* const* params, T* residual) const {
    const T* theta = params[0];
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> d(params[1]);
    const Eigen::Matrix<T, 3, 3> k = k_matrix_at<T>(*layout, theta, dtemp);
    const Eigen::Matrix<T, 3, 1> f = pre_k<T>(*layout, theta, u, dtemp);
    const Eigen::Matrix<T, 3, 1> e = f - k.inverse() * (T(g) * d);
    const Eigen::Matrix<T, 3, 1> r = w.cast<T>() * e;
    for (int i = 0; i < 3; ++i) residual[i] = r(i);
    return true;
  }
};

ceres::Solver::Options solver_options(int max_iterations) {
  ceres::Solver::Options o;
  o.minimizer_type = ceres::TRUST_REGION;
  o.trust_region_strategy_type = ceres::LEVENBERG_MARQUARDT;
  o.linear_solver_type = ceres::DENSE_QR;
  o.max_num_iterations = max_iterations;
  o.function_tolerance = 1e-14;
  o.gradient_tolerance = 1e-16;
  o.parameter_tolerance = 1e-14;
  o.logging_type = ceres::SILENT;
  o.minimizer_progress_to_stdout = false;
  o.num_threads = 1;
  return o;
}

Result<void> check_summary(const ceres::Solver::Summary& s, const Eigen::VectorXd& theta) {
  if (s.termination_type == ceres::FAILURE || s.termination_type == ceres::USER_FAILURE)
    return fail(ErrorCode::kNumerical, "Ceres failed: " + s.message);
  if (!theta.allFinite()) return fail(ErrorCode::kNumerical, "the fit produced non-finite parameters");
  return {};
}

}  // namespace

Result<FitOutput> fit_autocal(const FitProblem& p, const Eigen::VectorXd& theta0) {
  FitOutput out;
  out.theta = theta0;
  out.outlier.assign(p.poses.size(), false);
  const std::vector<double> sigma = radial_sigma(p, theta0, true);
  auto run = [&](double cauchy_scale) -> Result<int> {
    ceres::Problem problem;
    for (std::size_t i = 0; i < p.poses.size(); ++i) {
      if (!(p.use.empty() || p.use[i])) continue;
      auto* cost = new ceres::DynamicAutoDiffCostFunction<NormResidual, kStride>(
          new NormResidual{&p.layout, p.poses[i].mean, p.dtemp[i], p.g_mps2, 1.0 / sigma[i]});
      cost->AddParameterBlock(p.layout.size);
      cost->SetNumResiduals(1);
      problem.AddResidualBlock(cost, cauchy_scale > 0.0 ? new ceres::CauchyLoss(cauchy_scale) : nullptr,
                               out.theta.data());
    }
    ceres::Solver::Summary summary;
    ceres::Solve(solver_options(p.max_iterations), &problem, &summary);
    if (auto ok = check_summary(summary, out.theta); !ok) return std::unexpected(ok.error());
    out.converged = summary.termination_type == ceres::CONVERGENCE;
    return static_cast<int>(summary.iterations.size());
  };
  auto it = run(0.0);
  if (!it) return std::unexpected(it.error());
  out.iterations = *it;
  if (p.robust) {
    // Robust scale of the normalised residuals, then a Cauchy refit (2.385 = 95 % efficiency).
    std::vector<double> z;
    for (std::size_t i = 0; i < p.poses.size(); ++i) {
      if (!(p.use.empty() || p.use[i])) continue;
      const double r = apply_model(p.layout, out.theta, p.poses[i].mean, p.dtemp[i]).norm() - p.g_mps2;
      z.push_back(std::abs(r) / sigma[i]);
    }
    std::nth_element(z.begin(), z.begin() + static_cast<long>(z.size() / 2), z.end());
    const double s = std::max(1.0, 1.4826 * z[z.size() / 2]);
    auto it2 = run(2.385 * s);
    if (!it2) return std::unexpected(it2.error());
    out.iterations += *it2;
    for (std::size_t i = 0; i < p.poses.size(); ++i) {
      if (!(p.use.empty() || p.use[i])) continue;
      const double r = apply_model(p.layout, out.theta, p.poses[i].mean, p.dtemp[i]).norm() - p.g_mps2;
      out.outlier[i] = std::abs(r) / sigma[i] > 5.0 * s;
    }
  }
  out.directions = directions_from(p, out.theta);
  return out;
}

namespace {
Result<FitOutput> fit_with_directions(const FitProblem& p, const Eigen::VectorXd& theta0,
                                      const std::vector<Eigen::Vector3d>& d0, bool free_directions) {
  FitOutput out;
  out.theta = theta0;
  out.directions = d0;
  out.outlier.assign(p.poses.size(), false);
  ceres::Problem problem;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!(p.use.empty() || p.use[i])) continue;
    auto* cost = new ceres::DynamicAutoDiffCostFunction<DirectionResidual, kStride>(
        new DirectionResidual{&p.layout, p.poses[i].mean, p.dtemp[i], p.g_mps2, pose_whitening(p, i)});
    cost->AddParameterBlock(p.layout.size);
    cost->AddParameterBlock(3);
    cost->SetNumResiduals(3);
    problem.AddResidualBlock(cost, nullptr, out.theta.data(), out.directions[i].data());
    if (free_directions)
      problem.SetManifold(out.directions[i].data(), new ceres::SphereManifold<3>());
    else
      problem.SetParameterBlockConstant(out.directions[i].data());
  }
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options(p.max_iterations), &problem, &summary);
  if (auto ok = check_summary(summary, out.theta); !ok) return std::unexpected(ok.error());
  out.iterations = static_cast<int>(summary.iterations.size());
  out.converged = summary.termination_type == ceres::CONVERGENCE;
  for (auto& d : out.directions) d.normalize();
  return out;
}
}  // namespace

Result<FitOutput> fit_mle(const FitProblem& p, const Eigen::VectorXd& theta0) {
  return fit_with_directions(p, theta0, directions_from(p, theta0), true);
}

Result<FitOutput> refine_known(const FitProblem& p, const Eigen::VectorXd& theta0,
                               const std::vector<Eigen::Vector3d>& dirs) {
  return fit_with_directions(p, theta0, dirs, false);
}

}  // namespace calib::solver::detail
