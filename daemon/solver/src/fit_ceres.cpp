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
#include <string>
#include <type_traits>
#include <utility>

#include "fit.hpp"

namespace calib::solver::detail {
namespace {

struct NormResidual {
  const ModelLayout* layout;
  Eigen::Vector3d u;
  double dtemp;
  double g;
  double weight;
};

// weight·(‖a(θ)‖ − g) and its gradient weight·(a/‖a‖)ᵀ ∂a/∂θ, in closed form (apply_model_jacobian):
// the autocal fits evaluate it for every pose at every iteration, and Jets of the parameter
// count cost several times as much.
class NormCost final : public ceres::CostFunction {
 public:
  explicit NormCost(const NormResidual& r) : r_(r) {
    set_num_residuals(1);
    mutable_parameter_block_sizes()->push_back(r.layout->size);
  }
  bool Evaluate(double const* const* params, double* residual, double** jacobians) const override {
    ModelJacobian j;
    const Eigen::Vector3d a = apply_model_jacobian(*r_.layout, params[0], r_.u, r_.dtemp, j);
    const double norm = a.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) return false;  // no gradient at a = 0: Ceres backs off
    residual[0] = r_.weight * (norm - r_.g);
    if (jacobians != nullptr && jacobians[0] != nullptr)
      Eigen::Map<Eigen::RowVectorXd>(jacobians[0], r_.layout->size).noalias() = (r_.weight / norm) * a.transpose() * j;
    return true;
  }

 private:
  NormResidual r_;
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

// Fixed-size autodiff for the layout's parameter count: one pass of Jet<double, N> per residual,
// on the stack. (DynamicAutoDiffCostFunction evaluates the residual once per 4 parameters and
// allocates its Jets at every evaluation: it was most of the time of a fit.) The counts are
// those of the models the iterative fits solve: m6, m9, m9q, m12, m12q, each with or without
// the 6 temperature terms.
using FittedSizes = std::integer_sequence<int, 6, 9, 12, 15, 18, 21>;

// The cost function `make(std::integral_constant<int, N>{})` for N == size; nullptr for a size
// no model has.
template <typename Make, int... kSizes>
ceres::CostFunction* cost_for_size(int size, Make&& make, std::integer_sequence<int, kSizes...> /*sizes*/) {
  ceres::CostFunction* cost = nullptr;
  (void)((size == kSizes && (cost = make(std::integral_constant<int, kSizes>{}), true)) || ...);
  return cost;
}

// The residual above with the parameter blocks as separate arguments (AutoDiffCostFunction's form).
struct FixedDirectionResidual {
  DirectionResidual r;
  template <typename T>
  bool operator()(const T* theta, const T* d, T* residual) const {
    const T* const params[] = {theta, d};
    return r(params, residual);
  }
};

ceres::CostFunction* direction_cost(const DirectionResidual& r, int size) {
  return cost_for_size(
      size,
      [&]<int kN>(std::integral_constant<int, kN>) -> ceres::CostFunction* {
        return new ceres::AutoDiffCostFunction<FixedDirectionResidual, 3, kN, 3>(new FixedDirectionResidual{r});
      },
      FittedSizes{});
}

Result<void> unsupported_size(int size) {
  return fail(ErrorCode::kInternal, "no fitted model has " + std::to_string(size) + " parameters");
}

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
      auto* cost = new NormCost(NormResidual{&p.layout, p.poses[i].mean, p.dtemp[i], p.g_mps2, 1.0 / sigma[i]});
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
    ceres::CostFunction* cost = direction_cost(
        DirectionResidual{&p.layout, p.poses[i].mean, p.dtemp[i], p.g_mps2, pose_whitening(p, i)}, p.layout.size);
    if (cost == nullptr) return std::unexpected(unsupported_size(p.layout.size).error());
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
