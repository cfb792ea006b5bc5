// SPDX-License-Identifier: MIT
// Closed-form fits.
//  * Ellipsoid: the calibrated means satisfy ‖K(ū − b)‖ = g, i.e. (ū − b)ᵀ KᵀK (ū − b) = g²,
//    a quadric. Fit xᵀAx + 2Bᵀx = 1 linearly on normalised means x, recover b = −A⁻¹B and
//    KᵀK, then K lower-triangular by a reversed Cholesky factorisation (the m9 gauge).
//  * Known orientations: ū_i = b + M g d_i with M = K⁻¹ is linear in (M, b); weighted by
//    (Σ_i/n_i + σ_p² M Mᵀ)⁻¹ this generalised least squares is the maximum-likelihood estimate.
//  * Six-position (IEEE 1293): from the poses at ±g on each axis, b = mean of the pair means
//    and M's columns (ū₊ − ū₋)/2g; m6 keeps the diagonal only.
#include <Eigen/Cholesky>
#include <Eigen/QR>
#include <cmath>
#include <string>

#include "fit.hpp"

namespace calib::solver::detail {
namespace {

Eigen::Matrix3d lower_factor(const Eigen::Matrix3d& m, bool& ok) {
  // M = KᵀK with K lower-triangular: with P the exchange matrix, chol(PMP) = L' = P Kᵀ P.
  Eigen::Matrix3d p = Eigen::Matrix3d::Zero();
  p(0, 2) = p(1, 1) = p(2, 0) = 1.0;
  Eigen::LLT<Eigen::Matrix3d> llt(p * m * p);
  ok = llt.info() == Eigen::Success;
  const Eigen::Matrix3d l = llt.matrixL();
  return p * l.transpose() * p;
}

}  // namespace

Result<Eigen::VectorXd> fit_ellipsoid(const FitProblem& p, bool diagonal) {
  const int unknowns = diagonal ? 6 : 9;
  const int n = p.used_count();
  if (n < unknowns)
    return fail(ErrorCode::kInsufficientData,
                "ellipsoid fit needs at least " + std::to_string(unknowns) + " poses, got " + std::to_string(n));
  Eigen::Vector3d c0 = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < p.poses.size(); ++i)
    if (p.use.empty() || p.use[i]) c0 += p.poses[i].mean;
  c0 /= n;
  double s0 = 0.0;
  for (std::size_t i = 0; i < p.poses.size(); ++i)
    if (p.use.empty() || p.use[i]) s0 += (p.poses[i].mean - c0).squaredNorm();
  s0 = std::sqrt(s0 / n);
  if (!(s0 > 0.0) || !std::isfinite(s0))
    return fail(ErrorCode::kInsufficientData, "the pose means do not spread (all poses identical)");
  Eigen::MatrixXd a(n, unknowns);
  int row = 0;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!(p.use.empty() || p.use[i])) continue;
    const Eigen::Vector3d x = (p.poses[i].mean - c0) / s0;
    if (diagonal) {
      a.row(row) << x(0) * x(0), x(1) * x(1), x(2) * x(2), 2 * x(0), 2 * x(1), 2 * x(2);
    } else {
      a.row(row) << x(0) * x(0), x(1) * x(1), x(2) * x(2), 2 * x(0) * x(1), 2 * x(0) * x(2), 2 * x(1) * x(2), 2 * x(0),
          2 * x(1), 2 * x(2);
    }
    ++row;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  qr.setThreshold(1e-10);
  if (qr.rank() < unknowns)
    return fail(ErrorCode::kInsufficientData, "the poses do not determine an ellipsoid (badly spread orientations)");
  const Eigen::VectorXd v = qr.solve(Eigen::VectorXd::Ones(n));
  Eigen::Matrix3d qa = Eigen::Matrix3d::Zero();
  Eigen::Vector3d qb;
  if (diagonal) {
    qa.diagonal() = v.head<3>();
    qb = v.tail<3>();
  } else {
    qa << v(0), v(3), v(4), v(3), v(1), v(5), v(4), v(5), v(2);
    qb = v.tail<3>();
  }
  const Eigen::Vector3d xc = -qa.ldlt().solve(qb);
  const double rho = 1.0 + xc.dot(qa * xc);
  if (!(rho > 0.0) || !xc.allFinite())
    return fail(ErrorCode::kNumerical, "the ellipsoid fit did not give an ellipsoid");
  const Eigen::Matrix3d m = qa / rho * (p.g_mps2 * p.g_mps2) / (s0 * s0);
  bool ok = false;
  Eigen::Matrix3d k = lower_factor(m, ok);
  if (!ok || !k.allFinite())
    return fail(ErrorCode::kNumerical, "the ellipsoid fit did not give an ellipsoid (not positive definite)");
  if (diagonal) k = Eigen::Matrix3d(k.diagonal().asDiagonal());
  Eigen::Matrix3d kk = k;
  if (p.layout.k_count == 3) kk = Eigen::Matrix3d(k.diagonal().asDiagonal());
  return p.layout.pack(kk, c0 + s0 * xc);
}

Result<FitOutput> fit_known(const FitProblem& p, const std::vector<Eigen::Vector3d>& dirs) {
  const ModelLayout& l = p.layout;
  const auto entries = l.k_entries();
  const int unknowns = l.k_count + 3;
  const int n = p.used_count();
  if (3 * n < unknowns) return fail(ErrorCode::kInsufficientData, "too few poses for the known-orientation fit");
  Eigen::MatrixXd a = Eigen::MatrixXd::Zero(3 * n, unknowns);
  Eigen::VectorXd y(3 * n);
  int row = 0;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (!(p.use.empty() || p.use[i])) continue;
    Eigen::MatrixXd block = Eigen::MatrixXd::Zero(3, unknowns);
    for (int e = 0; e < l.k_count; ++e) {
      const auto [r, c] = entries[static_cast<std::size_t>(e)];
      block(r, e) = p.g_mps2 * dirs[i](c);
    }
    block.rightCols<3>().setIdentity();
    const Eigen::Matrix3d w = pose_whitening(p, i);
    a.middleRows(3 * row, 3) = w * block;
    y.segment<3>(3 * row) = w * p.poses[i].mean;
    ++row;
  }
  Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(a);
  if (qr.rank() < unknowns) return fail(ErrorCode::kInsufficientData, "the known orientations are coplanar or too few");
  const Eigen::VectorXd x = qr.solve(y);
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  for (int e = 0; e < l.k_count; ++e) {
    const auto [r, c] = entries[static_cast<std::size_t>(e)];
    m(r, c) = x(e);
  }
  if (std::abs(m.determinant()) <= 0.0 || !m.allFinite())
    return fail(ErrorCode::kNumerical, "the known-orientation fit gave a singular matrix");
  FitOutput out;
  out.theta = l.pack(m.inverse(), x.tail<3>());
  out.directions = dirs;
  out.outlier.assign(p.poses.size(), false);
  return out;
}

Result<FitOutput> fit_six_position(const FitProblem& p, const std::vector<Eigen::Vector3d>& dirs) {
  const ModelLayout& l = p.layout;
  // Pose index nearest each of +x, −x, +y, −y, +z, −z.
  int pick[3][2];
  for (int axis = 0; axis < 3; ++axis) {
    for (int s = 0; s < 2; ++s) {
      const double sign = s == 0 ? 1.0 : -1.0;
      double best = 0.9;  // within ~25°
      pick[axis][s] = -1;
      for (std::size_t i = 0; i < p.poses.size(); ++i) {
        if (!(p.use.empty() || p.use[i])) continue;
        const double c = sign * dirs[i](axis);
        if (c > best) {
          best = c;
          pick[axis][s] = static_cast<int>(i);
        }
      }
      if (pick[axis][s] < 0)
        return fail(ErrorCode::kInsufficientData, std::string("six-position needs a pose at ") + (s == 0 ? "+" : "-") +
                                                      static_cast<char>('x' + axis) + "g");
    }
  }
  Eigen::Matrix3d m = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (int axis = 0; axis < 3; ++axis) {
    const Eigen::Vector3d up = p.poses[static_cast<std::size_t>(pick[axis][0])].mean;
    const Eigen::Vector3d down = p.poses[static_cast<std::size_t>(pick[axis][1])].mean;
    m.col(axis) = (up - down) / (2.0 * p.g_mps2);
    if (l.k_count == 3)
      b(axis) = 0.5 * (up(axis) + down(axis));
    else
      b += 0.5 * (up + down) / 3.0;
  }
  if (l.k_count == 3) m = Eigen::Matrix3d(m.diagonal().asDiagonal());
  if (std::abs(m.determinant()) <= 0.0 || !m.allFinite())
    return fail(ErrorCode::kNumerical, "six-position poses give a singular matrix");
  FitOutput out;
  out.theta = l.pack(m.inverse(), b);
  out.directions = dirs;
  out.outlier.assign(p.poses.size(), false);
  return out;
}

}  // namespace calib::solver::detail
