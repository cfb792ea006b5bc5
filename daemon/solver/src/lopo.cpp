// SPDX-License-Identifier: MIT
// Leave-one-pose-out prediction error: every used pose is predicted by a fit without it
// (same method, Ceres), RMS of its ‖a‖ − g. NaN when the fit would be under-determined with one
// pose fewer or no refit succeeds.
// Start of each refit: the full solution, moved for autocal (without the robust loss) by one
// Gauss–Newton step of the problem without the pose, from the Jacobian of the full problem less
// that pose's row. The refit then starts next to its minimum and Ceres needs a step or two
// instead of five or six (it still runs to the same tolerances).
#include <Eigen/Cholesky>
#include <cmath>
#include <limits>

#include "calib/solver/crlb.hpp"
#include "steps.hpp"

namespace calib::solver::detail {
namespace {

// Weighted residuals r_i = (‖a_i‖ − g)/σ_i and their gradients j_i (rows of J) at θ, with the
// weights a refit started at θ uses (σ: radial noise and floor at θ, as fit_autocal computes them).
struct NormSystem {
  Eigen::MatrixXd j;  // poses × P
  Eigen::VectorXd r;
};

NormSystem norm_system(const FitProblem& p, const Eigen::VectorXd& theta, const std::vector<double>& sigma) {
  NormSystem s;
  s.j = Eigen::MatrixXd::Zero(static_cast<Eigen::Index>(p.poses.size()), p.layout.size);
  s.r = Eigen::VectorXd::Zero(s.j.rows());
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!(p.use.empty() || p.use[i])) continue;
    const Eigen::Vector3d a = apply_model(p.layout, theta, p.poses[i].mean, p.dtemp[i]);
    const Eigen::MatrixXd da = jacobian_theta(p.layout, theta, p.poses[i].mean, p.dtemp[i]);
    const auto row = static_cast<Eigen::Index>(i);
    s.j.row(row) = a.normalized().transpose() * da / sigma[i];
    s.r(row) = (a.norm() - p.g_mps2) / sigma[i];
  }
  return s;
}

// Σ over the used poses but `left_out` of ((‖a_j(θ)‖ − g)/σ_j)², σ from the full system.
double cost_without(const FitProblem& p, const Eigen::VectorXd& theta, const std::vector<double>& sigma,
                    std::size_t left_out) {
  double c = 0.0;
  for (std::size_t j = 0; j < p.poses.size(); ++j) {
    if (j == left_out || !(p.use.empty() || p.use[j])) continue;
    const double r = (apply_model(p.layout, theta, p.poses[j].mean, p.dtemp[j]).norm() - p.g_mps2) / sigma[j];
    c += r * r;
  }
  return c;
}

}  // namespace

double leave_one_pose_out(const FitProblem& p, const SolveOptions& opt, const std::vector<Eigen::Vector3d>& dirs,
                          const FitOutput& fit) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int used = p.used_count();
  if (used < 2 || !validate_inputs(p.poses.first(static_cast<std::size_t>(used - 1)), opt).has_value()) return nan;
  const bool newton_start = opt.method == Method::kAutocal && !p.robust;
  NormSystem full;
  Eigen::MatrixXd h;
  Eigen::VectorXd g;
  std::vector<double> sigma;
  if (newton_start) {
    sigma = radial_sigma(p, fit.theta, true);
    full = norm_system(p, fit.theta, sigma);
    h = full.j.transpose() * full.j;
    g = full.j.transpose() * full.r;
  }
  double ss = 0.0;
  int ok = 0;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (fit.outlier[i] || !(p.use.empty() || p.use[i])) continue;
    FitProblem q = p;
    if (q.use.empty()) q.use.assign(p.poses.size(), true);
    q.use[i] = false;
    q.max_iterations = 30;
    Eigen::VectorXd start = fit.theta;
    if (newton_start) {
      const auto row = static_cast<Eigen::Index>(i);
      const Eigen::MatrixXd hi = h - full.j.row(row).transpose() * full.j.row(row);
      const Eigen::LLT<Eigen::MatrixXd> llt(hi);
      const Eigen::VectorXd step = llt.solve(-(g - full.j.row(row).transpose() * full.r(row)));
      // Taken only when it lowers the cost of the problem without the pose (a nearly singular
      // system could throw the start far off).
      if (llt.info() == Eigen::Success && step.allFinite() &&
          cost_without(p, fit.theta + step, sigma, i) < cost_without(p, fit.theta, sigma, i))
        start += step;
    }
    auto f = run_method(q, opt, dirs, &start);
    if (!f) continue;
    const double e = apply_model(p.layout, f->theta, p.poses[i].mean, p.dtemp[i]).norm() - opt.g_mps2;
    ss += e * e;
    ++ok;
  }
  return ok > 0 ? std::sqrt(ss / ok) : nan;
}

}  // namespace calib::solver::detail
