// SPDX-License-Identifier: MIT
// Method dispatch: one fit of opt.method on a FitProblem (see fit.hpp for the model
//   a = K(T)·(ũ + q∘ũ²), ũ = u − b(T)); self-calibration starts from the ellipsoid fit and
// first checks the spread of the pose directions it implies.
#include <fmt/format.h>

#include "steps.hpp"

namespace calib::solver::detail {
namespace {

Result<Eigen::VectorXd> initial_guess(const FitProblem& p) {
  const bool general = p.layout.k_count > 3 && p.used_count() >= 9;
  return fit_ellipsoid(p, !general);
}

}  // namespace

Result<FitOutput> run_method(const FitProblem& p, const SolveOptions& opt, const std::vector<Eigen::Vector3d>& dirs,
                             const Eigen::VectorXd* start) {
  switch (opt.method) {
    case Method::kSixPosition:
      return fit_six_position(p, dirs);
    case Method::kKnown: {
      auto lin = fit_known(p, dirs);
      if (!lin || (p.layout.q_offset < 0 && p.layout.btc_offset < 0)) return lin;
      return refine_known(p, start ? *start : lin->theta, dirs);
    }
    case Method::kEllipsoid: {
      auto theta = fit_ellipsoid(p, p.layout.k_count == 3);
      if (!theta) return std::unexpected(theta.error());
      FitOutput out;
      out.theta = *theta;
      out.directions = directions_from(p, *theta);
      out.outlier.assign(p.poses.size(), false);
      return out;
    }
    case Method::kAutocal:
    case Method::kMle: {
      Eigen::VectorXd theta0;
      if (start) {
        theta0 = *start;
      } else {
        auto guess = initial_guess(p);
        if (!guess) return std::unexpected(guess.error());
        theta0 = *guess;
        const double spread = direction_spread(directions_from(p, theta0), p.use);
        if (spread < 0.02)
          return fail(ErrorCode::kInsufficientData,
                      fmt::format("pose orientations are badly spread (smallest eigenvalue of mean d·dᵀ "
                                  "{:.3g} < 0.02): add poses around all axes",
                                  spread));
      }
      return opt.method == Method::kAutocal ? fit_autocal(p, theta0) : fit_mle(p, theta0);
    }
  }
  return fail(ErrorCode::kInternal, "unknown method");
}

}  // namespace calib::solver::detail
