// SPDX-License-Identifier: MIT
// Iterative fits with the dense Levenberg–Marquardt of lm.hpp (Jacobians by forward-mode Jets).
//  * autocal: min_θ Σ_i ρ(w_i² (‖a_i(θ)‖ − g)²), w_i = 1/√(σ_r,i² + σ_p²) (radial noise of pose i
//    at the start point plus the per-pose floor), ρ = identity or Cauchy; with the robust loss,
//    poses whose normalised residual exceeds 5 robust σ are flagged as outliers.
//  * mle: unknowns θ and a unit vector d_i per pose (two tangent parameters each, d ← normalise(d
//    + δ₁e₁ + δ₂e₂) with e₁, e₂ ⟂ d); residual L_i (ũ_i + q∘ũ_i² − K(T_i)⁻¹ g d_i),
//    L_iᵀ L_i = (Σ_i/n_i + σ_p² M Mᵀ)⁻¹ (the (1 + 2qũ) factor of the noise propagation is
//    neglected: q ũ ≪ 1).
//  * known refinement: the mle residual with d_i held constant.
// Inputs are validated by solve() before any fit runs.
#include <ceres/jet.h>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <algorithm>
#include <cmath>

#include "fit.hpp"
#include "lm.hpp"

namespace calib::solver::detail {
namespace {

using ThetaJet = ceres::Jet<double, kMaxParameters>;
using PoseJet = ceres::Jet<double, kMaxParameters + 3>;

std::vector<std::size_t> used_poses(const FitProblem& p) {
  std::vector<std::size_t> u;
  for (std::size_t i = 0; i < p.poses.size(); ++i)
    if (p.use.empty() || p.use[i]) u.push_back(i);
  return u;
}

// Two unit vectors completing d to an orthonormal basis (a fixed function of d).
Eigen::Matrix<double, 3, 2> tangent_basis(const Eigen::Vector3d& d) {
  Eigen::Index k = 0;
  d.cwiseAbs().minCoeff(&k);
  Eigen::Vector3d a = Eigen::Vector3d::Zero();
  a(k) = 1.0;
  const Eigen::Vector3d e1 = (a - a.dot(d) * d).normalized();
  Eigen::Matrix<double, 3, 2> b;
  b.col(0) = e1;
  b.col(1) = d.cross(e1);
  return b;
}

Result<void> check_theta(const LmSummary& s, const Eigen::VectorXd& theta) {
  if (!s.ok) return fail(ErrorCode::kNumerical, "the fit could not be evaluated at its start");
  if (!theta.allFinite()) return fail(ErrorCode::kNumerical, "the fit produced non-finite parameters");
  return {};
}

}  // namespace

Result<FitOutput> fit_autocal(const FitProblem& p, const Eigen::VectorXd& theta0) {
  FitOutput out;
  out.theta = theta0;
  out.outlier.assign(p.poses.size(), false);
  const std::vector<double> sigma = radial_sigma(p, theta0, true);
  const std::vector<std::size_t> used = used_poses(p);
  const int np = p.layout.size;
  auto eval = [&](const Eigen::VectorXd& theta, Eigen::VectorXd& r, Eigen::MatrixXd& j) {
    r.resize(static_cast<Eigen::Index>(used.size()));
    j.resize(static_cast<Eigen::Index>(used.size()), np);
    std::vector<ThetaJet> t(static_cast<std::size_t>(np));
    for (int k = 0; k < np; ++k) t[static_cast<std::size_t>(k)] = ThetaJet(theta(k), k);
    for (std::size_t row = 0; row < used.size(); ++row) {
      const std::size_t i = used[row];
      const Eigen::Matrix<ThetaJet, 3, 1> a = apply_model<ThetaJet>(p.layout, t.data(), p.poses[i].mean, p.dtemp[i]);
      const ThetaJet e = (a.norm() - ThetaJet(p.g_mps2)) / sigma[i];
      r(static_cast<Eigen::Index>(row)) = e.a;
      j.row(static_cast<Eigen::Index>(row)) = e.v.head(np).transpose();
    }
    return true;
  };
  auto plus = [](const Eigen::VectorXd& x, const Eigen::VectorXd& d) -> Eigen::VectorXd { return x + d; };
  auto run = [&](double cauchy_scale) -> Result<int> {
    const LmSummary s = levenberg_marquardt(out.theta, eval, plus, p.max_iterations, cauchy_scale);
    if (auto ok = check_theta(s, out.theta); !ok) return std::unexpected(ok.error());
    out.converged = s.converged;
    return s.iterations;
  };
  auto it = run(0.0);
  if (!it) return std::unexpected(it.error());
  out.iterations = *it;
  if (p.robust) {
    // Robust scale of the normalised residuals, then a Cauchy refit (2.385 = 95 % efficiency).
    std::vector<double> z;
    for (std::size_t i : used)
      z.push_back(std::abs(apply_model(p.layout, out.theta, p.poses[i].mean, p.dtemp[i]).norm() - p.g_mps2) / sigma[i]);
    std::nth_element(z.begin(), z.begin() + static_cast<long>(z.size() / 2), z.end());
    const double s = std::max(1.0, 1.4826 * z[z.size() / 2]);
    auto it2 = run(2.385 * s);
    if (!it2) return std::unexpected(it2.error());
    out.iterations += *it2;
    for (std::size_t i : used) {
      const double r = apply_model(p.layout, out.theta, p.poses[i].mean, p.dtemp[i]).norm() - p.g_mps2;
      out.outlier[i] = std::abs(r) / sigma[i] > 5.0 * s;
    }
  }
  out.directions = directions_from(p, out.theta);
  return out;
}

namespace {

struct DirState {
  Eigen::VectorXd theta;
  std::vector<Eigen::Vector3d> d;  // all poses (unused ones untouched)
};

Result<FitOutput> fit_with_directions(const FitProblem& p, const Eigen::VectorXd& theta0,
                                      const std::vector<Eigen::Vector3d>& d0, bool free_directions) {
  const std::vector<std::size_t> used = used_poses(p);
  const int np = p.layout.size;
  const int nd = free_directions ? 2 : 0;
  std::vector<Eigen::Matrix3d> w;
  for (std::size_t i : used) w.push_back(pose_whitening(p, i));
  DirState x{theta0, d0};
  for (auto& d : x.d) d.normalize();
  auto eval = [&](const DirState& s, Eigen::VectorXd& r, Eigen::MatrixXd& j) {
    const auto m = static_cast<Eigen::Index>(3 * used.size());
    r.resize(m);
    j = Eigen::MatrixXd::Zero(m, np + nd * static_cast<Eigen::Index>(used.size()));
    std::vector<PoseJet> t(static_cast<std::size_t>(np));
    for (int k = 0; k < np; ++k) t[static_cast<std::size_t>(k)] = PoseJet(s.theta(k), k);
    for (std::size_t row = 0; row < used.size(); ++row) {
      const std::size_t i = used[row];
      Eigen::Matrix<PoseJet, 3, 1> d;
      for (int c = 0; c < 3; ++c) d(c) = PoseJet(s.d[i](c), np + c);
      const Eigen::Matrix<PoseJet, 3, 3> k = k_matrix_at<PoseJet>(p.layout, t.data(), p.dtemp[i]);
      const Eigen::Matrix<PoseJet, 3, 1> f = pre_k<PoseJet>(p.layout, t.data(), p.poses[i].mean, p.dtemp[i]);
      const Eigen::Matrix<PoseJet, 3, 1> e = w[row].cast<PoseJet>() * (f - k.inverse() * (PoseJet(p.g_mps2) * d));
      const auto r0 = static_cast<Eigen::Index>(3 * row);
      Eigen::Matrix3d jd;
      for (int c = 0; c < 3; ++c) {
        r(r0 + c) = e(c).a;
        j.block(r0 + c, 0, 1, np) = e(c).v.head(np).transpose();
        jd.row(c) = e(c).v.segment<3>(np).transpose();
      }
      if (free_directions)
        j.block(r0, np + 2 * static_cast<Eigen::Index>(row), 3, 2) = jd * tangent_basis(s.d[i]);
    }
    return true;
  };
  auto plus = [&](const DirState& s, const Eigen::VectorXd& delta) {
    DirState n = s;
    n.theta += delta.head(np);
    if (free_directions)
      for (std::size_t row = 0; row < used.size(); ++row) {
        const std::size_t i = used[row];
        n.d[i] = (s.d[i] + tangent_basis(s.d[i]) * delta.segment<2>(np + 2 * static_cast<Eigen::Index>(row))).normalized();
      }
    return n;
  };
  const LmSummary s = levenberg_marquardt(x, eval, plus, p.max_iterations);
  if (auto ok = check_theta(s, x.theta); !ok) return std::unexpected(ok.error());
  FitOutput out;
  out.theta = x.theta;
  out.directions = x.d;
  out.outlier.assign(p.poses.size(), false);
  out.iterations = s.iterations;
  out.converged = s.converged;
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
