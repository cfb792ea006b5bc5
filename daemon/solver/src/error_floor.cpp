// SPDX-License-Identifier: MIT
// REML estimate of the per-pose error floor σ_p² and the externally studentised outlier
// statistics on the linearised residual system (see error_floor.hpp for the model).
// The objective is one-dimensional and cheap (N blocks of 1 or 3 rows, P ≤ 24 columns): a
// logarithmic grid, then a golden-section refinement around the best grid point.
#include "error_floor.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>

#include "calib/solver/crlb.hpp"

namespace calib::solver::detail {
namespace {

// The whitened system at one floor t, stacked: rows k·i … k·i + k − 1 are block i. One matrix
// product then gives the normal equations; the REML search evaluates this hundreds of times per
// solve (a grid, a golden section, up to five floor rounds), and with small heap matrices per
// pose it was a quarter of the instructions of a whole `calibctl solve`.
struct Whitened {
  Eigen::MatrixXd x;  // x̃ = L_i⁻¹X_i, L_i L_iᵀ = V_i = N_i + t I
  Eigen::VectorXd y;  // ỹ = L_i⁻¹y_i
  Eigen::MatrixXd f;  // x̃ᵀ x̃
  Eigen::VectorXd b;  // x̃ᵀ ỹ
  double yy = 0.0;
  double logdet_v = 0.0;
  bool ok = true;
};

Whitened whiten(const ResidualSystem& s, double t) {
  Whitened w;
  const Eigen::Index p = s.x.empty() ? 0 : s.x.front().cols();
  const Eigen::Index k = s.block;
  w.x.resize(k * static_cast<Eigen::Index>(s.y.size()), p);
  w.y.resize(w.x.rows());
  using Cov = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, 3, 3>;
  for (std::size_t i = 0; i < s.y.size(); ++i) {
    const Eigen::Index row = k * static_cast<Eigen::Index>(i);
    if (k == 1) {  // the norm methods: V_i is a variance
      const double v = s.noise[i](0, 0) + t;
      if (!(v > 0.0)) {
        w.ok = false;
        return w;
      }
      const double l = std::sqrt(v);
      w.logdet_v += 2.0 * std::log(l);
      w.x.row(row) = s.x[i] / l;
      w.y(row) = s.y[i](0) / l;
      continue;
    }
    Cov v = s.noise[i];
    v.diagonal().array() += t;
    const Eigen::LLT<Cov> llt(v);
    if (llt.info() != Eigen::Success) {
      w.ok = false;
      return w;
    }
    w.logdet_v += 2.0 * llt.matrixLLT().diagonal().array().log().sum();
    w.x.middleRows(row, k) = llt.matrixL().solve(s.x[i]);
    w.y.segment(row, k) = llt.matrixL().solve(s.y[i]);
  }
  w.f = w.x.transpose() * w.x;
  w.b = w.x.transpose() * w.y;
  w.yy = w.y.squaredNorm();
  return w;
}

double reml_objective(const ResidualSystem& s, double t) {
  const Whitened w = whiten(s, t);
  if (!w.ok) return std::numeric_limits<double>::infinity();
  const Eigen::LLT<Eigen::MatrixXd> llt(w.f);
  if (llt.info() != Eigen::Success) return std::numeric_limits<double>::infinity();
  const double logdet_f = 2.0 * llt.matrixLLT().diagonal().array().log().sum();
  const double rpr = w.yy - w.b.dot(llt.solve(w.b));
  return w.logdet_v + logdet_f + rpr;
}

// Typical white-noise variance of one equation: the scale of the search.
double noise_scale(const ResidualSystem& s) {
  std::vector<double> v;
  for (const auto& n : s.noise) v.push_back(n.trace() / s.block);
  if (v.empty()) return 0.0;
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  const double m = v[v.size() / 2];
  return m > 0.0 && std::isfinite(m) ? m : 1e-12;
}

double median_finite(std::vector<double> q) {
  std::erase_if(q, [](double x) { return !std::isfinite(x); });
  if (q.empty()) return std::numeric_limits<double>::quiet_NaN();
  std::nth_element(q.begin(), q.begin() + static_cast<long>(q.size() / 2), q.end());
  return q[q.size() / 2];
}

}  // namespace

ResidualSystem residual_system(const FitProblem& p, const FitOutput& fit, bool known_directions,
                               const std::vector<bool>& use) {
  ResidualSystem s;
  s.block = known_directions ? 3 : 1;
  const ModelLayout& l = p.layout;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    const PoseWindow& w = p.poses[i];
    const Eigen::Vector3d a = apply_model(l, fit.theta, w.mean, p.dtemp[i]);
    const Eigen::Matrix3d du = model_du(l, fit.theta, w.mean, p.dtemp[i]);
    const Eigen::MatrixXd j = jacobian_theta(l, fit.theta, w.mean, p.dtemp[i]);
    const Eigen::Matrix3d c = du * p.cov[i] * du.transpose() / static_cast<double>(w.n);
    s.pose.push_back(i);
    if (known_directions) {
      s.y.emplace_back(a - p.g_mps2 * fit.directions[i]);
      s.x.emplace_back(j);
      s.noise.emplace_back(c);
    } else {
      const Eigen::Vector3d d = a.normalized();
      s.y.push_back(Eigen::VectorXd::Constant(1, a.norm() - p.g_mps2));
      s.x.emplace_back(d.transpose() * j);
      s.noise.push_back(Eigen::MatrixXd::Constant(1, 1, (d.transpose() * c * d).value()));
    }
  }
  return s;
}

double reml_floor_var(const ResidualSystem& s) {
  const Eigen::Index params = s.x.empty() ? 0 : s.x.front().cols();
  if (static_cast<Eigen::Index>(s.y.size()) * s.block <= params) return 0.0;  // nothing to estimate from
  const double s0 = noise_scale(s);
  constexpr int kLo = -24, kHi = 40;  // t from 1e-6 to 1e10 × the noise variance
  auto grid = [&](double j) { return s0 * std::pow(10.0, j / 4.0); };
  double best = reml_objective(s, 0.0);
  int best_j = kLo - 1;  // kLo − 1 stands for t = 0
  for (int j = kLo; j <= kHi; ++j) {
    const double f = reml_objective(s, grid(j));
    if (f < best) {
      best = f;
      best_j = j;
    }
  }
  if (best_j < kLo) return 0.0;
  // Golden section on the exponent between the neighbours of the best grid point.
  double lo = best_j - 1.0, hi = best_j + 1.0;
  const double r = (std::sqrt(5.0) - 1.0) / 2.0;
  double x1 = hi - r * (hi - lo), x2 = lo + r * (hi - lo);
  double f1 = reml_objective(s, grid(x1)), f2 = reml_objective(s, grid(x2));
  for (int it = 0; it < 30; ++it) {
    if (f1 < f2) {
      hi = x2;
      x2 = x1;
      f2 = f1;
      x1 = hi - r * (hi - lo);
      f1 = reml_objective(s, grid(x1));
    } else {
      lo = x1;
      x1 = x2;
      f1 = f2;
      x2 = lo + r * (hi - lo);
      f2 = reml_objective(s, grid(x2));
    }
  }
  const double t = grid(0.5 * (lo + hi));
  return reml_objective(s, t) <= reml_objective(s, 0.0) ? t : 0.0;
}

std::vector<double> studentised_statistics(const ResidualSystem& s, double t) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<double> q(s.y.size(), nan);
  const Whitened w = whiten(s, t);
  if (!w.ok) return q;
  const Eigen::LLT<Eigen::MatrixXd> llt(w.f);
  if (llt.info() != Eigen::Success) return q;
  // Leverages: the diagonal blocks of H = x̃ (x̃ᵀx̃)⁻¹ x̃ᵀ.
  const Eigen::MatrixXd solved = llt.solve(w.x.transpose());
  const Eigen::Index k = s.block;
  using Cov = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::ColMajor, 3, 3>;
  for (std::size_t i = 0; i < s.y.size(); ++i) {
    const Eigen::Index row = k * static_cast<Eigen::Index>(i);
    const Cov h = w.x.middleRows(row, k) * solved.middleCols(row, k);
    const Cov m = Cov::Identity(k, k) - h;
    const Eigen::SelfAdjointEigenSolver<Cov> es(m);
    if (es.info() != Eigen::Success || es.eigenvalues().minCoeff() < 1e-9) continue;
    const auto y = w.y.segment(row, k);
    q[i] = y.dot(es.eigenvectors() * es.eigenvalues().cwiseInverse().asDiagonal() * es.eigenvectors().transpose() * y);
  }
  return q;
}

double robust_floor_var(const ResidualSystem& s) {
  const double target = s.block == 1 ? 0.4549 : 2.366;  // χ²_k medians
  auto med = [&](double t) { return median_finite(studentised_statistics(s, t)); };
  const double m0 = med(0.0);
  if (!(m0 > target)) return 0.0;
  const double s0 = noise_scale(s);
  double lo = std::log(s0 * 1e-8), hi = std::log(s0);
  for (int k = 0; k < 40 && med(std::exp(hi)) > target; ++k) hi += std::log(10.0);
  for (int it = 0; it < 40; ++it) {
    const double mid = 0.5 * (lo + hi);
    (med(std::exp(mid)) > target ? lo : hi) = mid;
  }
  return std::exp(hi);
}

double outlier_bound(int block) {
  return block == 1 ? 23.93 : 30.66;
}

}  // namespace calib::solver::detail
