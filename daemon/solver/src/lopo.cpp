// SPDX-License-Identifier: MIT
// Leave-one-pose-out prediction error: every used pose is predicted by a fit without it
// (same method, Ceres started from the full solution), RMS of its ‖a‖ − g. NaN when the fit
// would be under-determined with one pose fewer or no refit succeeds.
#include <cmath>
#include <limits>

#include "steps.hpp"

namespace calib::solver::detail {

double leave_one_pose_out(const FitProblem& p, const SolveOptions& opt, const std::vector<Eigen::Vector3d>& dirs,
                          const FitOutput& fit) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const int used = p.used_count();
  if (used < 2 || !validate_inputs(p.poses.first(static_cast<std::size_t>(used - 1)), opt).has_value()) return nan;
  double ss = 0.0;
  int ok = 0;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (fit.outlier[i] || !(p.use.empty() || p.use[i])) continue;
    FitProblem q = p;
    if (q.use.empty()) q.use.assign(p.poses.size(), true);
    q.use[i] = false;
    q.max_iterations = 30;  // started from the full solution
    auto f = run_method(q, opt, dirs, &fit.theta);
    if (!f) continue;
    const double e = apply_model(p.layout, f->theta, p.poses[i].mean, p.dtemp[i]).norm() - opt.g_mps2;
    ss += e * e;
    ++ok;
  }
  return ok > 0 ? std::sqrt(ss / ok) : nan;
}

}  // namespace calib::solver::detail
