// SPDX-License-Identifier: MIT
// A small dense Levenberg–Marquardt minimiser for the solver's problems (≤ 24 model parameters,
// plus 2 tangent parameters per pose for mle): ½ Σ_k ρ(r_k²) with ρ = identity or the Cauchy
// loss c² log(1 + s/c²) (applied by iteratively reweighting the rows with √ρ'(r_k²), which has the
// same stationary points). Steps are solved on the column-normalised normal equations
// (Marquardt's scaling: invariant to the units of the parameters — K in 1e-3, b in 3e4 counts),
// with the trust-region update of Nielsen (λ ← λ·max(1/3, 1 − (2ρ − 1)³), ×2ⁿ on failure).
// It replaces Ceres so that the offline tools load no sparse-algebra, BLAS or logging libraries.
// Converged: relative cost decrease < 1e-14, scaled gradient < 1e-12‖r‖, scaled step < 1e-12‖r‖,
// or no step improves the cost at λ = 1e16. Not converged: the iteration limit was reached.
#pragma once

#include <Eigen/Cholesky>
#include <Eigen/Core>
#include <cmath>

namespace calib::solver::detail {

struct LmSummary {
  int iterations = 0;
  bool converged = false;
  bool ok = true;  // false: the evaluation failed or produced non-finite values at the start
};

// eval(x, r, J) → bool fills r (m) and J (m × n) at x; plus(x, δ) returns x ⊞ δ.
template <class X, class Eval, class Plus>
LmSummary levenberg_marquardt(X& x, Eval&& eval, Plus&& plus, int max_iterations, double cauchy_c = 0.0) {
  LmSummary s;
  Eigen::VectorXd r, r_new;
  Eigen::MatrixXd j, j_new;
  if (!eval(x, r, j) || !r.allFinite() || !j.allFinite()) {
    s.ok = false;
    return s;
  }
  const double c2 = cauchy_c * cauchy_c;
  auto cost_of = [&](const Eigen::VectorXd& v) {
    if (c2 <= 0.0) return 0.5 * v.squaredNorm();
    double c = 0.0;
    for (Eigen::Index k = 0; k < v.size(); ++k) c += 0.5 * c2 * std::log1p(v(k) * v(k) / c2);
    return c;
  };
  double cost = cost_of(r);
  double lambda = 1e-4, nu = 2.0;
  for (s.iterations = 0; s.iterations < max_iterations; ++s.iterations) {
    Eigen::VectorXd w = Eigen::VectorXd::Ones(r.size());
    if (c2 > 0.0)
      for (Eigen::Index k = 0; k < r.size(); ++k) w(k) = 1.0 / std::sqrt(1.0 + r(k) * r(k) / c2);
    const Eigen::MatrixXd jw = w.asDiagonal() * j;
    const Eigen::VectorXd rw = w.cwiseProduct(r);
    const Eigen::MatrixXd a = jw.transpose() * jw;
    const Eigen::VectorXd g = jw.transpose() * rw;
    Eigen::VectorXd d = a.diagonal().cwiseSqrt();
    for (Eigen::Index k = 0; k < d.size(); ++k)
      if (!(d(k) > 0.0)) d(k) = 1.0;
    const Eigen::VectorXd gs = g.cwiseQuotient(d);
    const double rnorm = rw.norm();
    if (gs.lpNorm<Eigen::Infinity>() <= 1e-12 * rnorm || rnorm == 0.0) {
      s.converged = true;
      return s;
    }
    const Eigen::MatrixXd as = d.cwiseInverse().asDiagonal() * a * d.cwiseInverse().asDiagonal();
    bool accepted = false;
    while (!accepted) {
      Eigen::MatrixXd m = as;
      m.diagonal().array() += lambda;
      const Eigen::VectorXd y = m.ldlt().solve(-gs);
      if (y.norm() <= 1e-12 * rnorm) {
        s.converged = true;
        return s;
      }
      const Eigen::VectorXd step = y.cwiseQuotient(d);
      const double predicted = -(g.dot(step) + 0.5 * step.dot(a * step));
      X trial = plus(x, step);
      if (step.allFinite() && eval(trial, r_new, j_new) && r_new.allFinite() && j_new.allFinite()) {
        const double cost_new = cost_of(r_new);
        if (cost_new < cost) {
          const double rho = predicted > 0.0 ? (cost - cost_new) / predicted : 1.0;
          lambda *= std::max(1.0 / 3.0, 1.0 - std::pow(2.0 * rho - 1.0, 3));
          nu = 2.0;
          const bool small = cost - cost_new <= 1e-14 * cost;
          x = std::move(trial);
          r.swap(r_new);
          j.swap(j_new);
          cost = cost_new;
          accepted = true;
          if (small) {
            s.converged = true;
            ++s.iterations;
            return s;
          }
          continue;
        }
      }
      lambda *= nu;
      nu *= 2.0;
      if (lambda > 1e16) {
        s.converged = true;  // no step lowers the cost: at the minimum to machine precision
        return s;
      }
    }
  }
  return s;
}

}  // namespace calib::solver::detail
