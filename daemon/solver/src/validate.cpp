// SPDX-License-Identifier: MIT
// Input validation before any Ceres problem exists (a failed Ceres CHECK would abort the
// process): finite pose statistics, positive sample counts, a valid model/method pair, enough
// poses for the parameters, and a temperature span for +t. Also the covariance floor.
#include <Eigen/Eigenvalues>
#include <cmath>
#include <cstdio>
#include <string>

#include "calib/solver/minimum_poses.hpp"
#include "calib/solver/solve.hpp"
#include "steps.hpp"

namespace calib::solver::detail {
namespace {
bool is_norm_method(Method m) {
  return m == Method::kAutocal || m == Method::kMle || m == Method::kEllipsoid;
}

std::string format_3g(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.3g", v);
  return buf;
}
}  // namespace

double pose_mean_flatness(std::span<const PoseWindow> poses) {
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  for (const auto& p : poses) c += p.mean;
  c /= static_cast<double>(poses.size());
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  for (const auto& p : poses) s += (p.mean - c) * (p.mean - c).transpose();
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s, Eigen::EigenvaluesOnly);
  const double largest = es.eigenvalues()(2);
  // Identical poses (no spread at all) are left to the fits, which say so.
  return largest > 0.0 ? es.eigenvalues()(0) / largest : 1.0;
}

Result<void> validate_inputs(std::span<const PoseWindow> poses, const SolveOptions& opt) {
  if (!pair_is_valid(opt.model, opt.method, opt.temperature_terms))
    return fail(
        ErrorCode::kInvalidArgument,
        "method '" + std::string(method_name(opt.method)) + "' cannot solve model '" +
            std::string(model_name(opt.model)) + (opt.temperature_terms ? "+t" : "") +
            (model_needs_known_orientation(opt.model) ? "' (it needs known orientations: use known or six-position)"
                                                      : "'"));
  if (!std::isfinite(opt.g_mps2) || opt.g_mps2 < 9.7 || opt.g_mps2 > 9.9)
    return fail(ErrorCode::kInvalidArgument, "g must be a finite value within [9.7, 9.9] m/s²");
  if (poses.empty()) return fail(ErrorCode::kInsufficientData, "no poses");
  for (std::size_t i = 0; i < poses.size(); ++i) {
    const PoseWindow& p = poses[i];
    if (p.n <= 0) return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(i) + " has n <= 0");
    if (!p.mean.allFinite() || !p.cov.allFinite())
      return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(i) + " has non-finite mean or covariance");
    if (p.gravity_dir && (!p.gravity_dir->allFinite() || !(p.gravity_dir->stableNorm() >= 0.5)))
      return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(i) + " has an invalid gravity_dir");
    if ((p.cov - p.cov.transpose()).cwiseAbs().maxCoeff() > 1e-6 * (p.cov.cwiseAbs().maxCoeff() + 1e-300))
      return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(i) + " covariance is not symmetric");
    if (p.cov.diagonal().minCoeff() < 0.0)
      return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(i) + " covariance has a negative variance");
  }
  const int n = static_cast<int>(poses.size());
  const int needed = poses_needed(opt.method, ModelLayout::make(opt.model, opt.temperature_terms));
  if (n < needed)
    return fail(ErrorCode::kInsufficientData, std::string(model_name(opt.model)) + (opt.temperature_terms ? "+t" : "") +
                                                  " with " + std::string(method_name(opt.method)) + " needs at least " +
                                                  std::to_string(needed) + " poses, got " + std::to_string(n));
  if (is_norm_method(opt.method)) {
    const double flatness = pose_mean_flatness(poses);
    if (flatness < kMinPoseMeanFlatness)
      return fail(ErrorCode::kInsufficientData,
                  "pose orientations are badly spread: the pose means lie nearly in a plane (flatness " +
                      format_3g(flatness) + " < " + format_3g(kMinPoseMeanFlatness) +
                      "; poses around all axes give 0.5 to 0.9), as when every pose points within about 30 degrees "
                      "of one direction: add poses around all axes (all six faces and some edges)");
  }
  if (opt.temperature_terms) {
    double lo = 1e300, hi = -1e300;
    for (const auto& p : poses) {
      if (!std::isfinite(p.temp_c)) return fail(ErrorCode::kInvalidArgument, "+t needs a temperature for every pose");
      lo = std::min(lo, p.temp_c);
      hi = std::max(hi, p.temp_c);
    }
    if (hi - lo < 2.0) return fail(ErrorCode::kInsufficientData, "+t needs poses spanning at least 2 °C");
  }
  return {};
}

int poses_needed(Method method, const ModelLayout& l) {
  if (is_norm_method(method)) return l.size;  // one equation (the norm) per pose
  if (method == Method::kSixPosition) return 6;
  return std::max(4, (l.size + 2) / 3);  // three equations per pose, ≥ 4 non-coplanar
}

Eigen::Matrix3d regularised_cov(const PoseWindow& w, double quantum_units) {
  const double floor = quantum_units > 0.0
                           ? quantum_units * quantum_units / 12.0
                           : std::max(1e-12 * (w.mean.squaredNorm() + 1e-300), 1e-9 * w.cov.trace() / 3.0);
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(0.5 * (w.cov + w.cov.transpose()));
  Eigen::Vector3d ev = es.eigenvalues().cwiseMax(floor);
  return es.eigenvectors() * ev.asDiagonal() * es.eigenvectors().transpose();
}

double direction_spread(const std::vector<Eigen::Vector3d>& dirs, const std::vector<bool>& use) {
  Eigen::Matrix3d s = Eigen::Matrix3d::Zero();
  int n = 0;
  for (std::size_t i = 0; i < dirs.size(); ++i) {
    if (!use.empty() && !use[i]) continue;
    s += dirs[i] * dirs[i].transpose();
    ++n;
  }
  if (n == 0) return 0.0;
  Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> es(s / n, Eigen::EigenvaluesOnly);
  return es.eigenvalues().minCoeff();
}

}  // namespace calib::solver::detail

namespace calib::solver {
int minimum_poses(Model model, Method method, bool temperature) {
  return detail::poses_needed(method, ModelLayout::make(model, temperature));
}
}  // namespace calib::solver
