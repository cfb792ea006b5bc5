// SPDX-License-Identifier: MIT
// solve(): runs one method for one model of a = K(T)·(ũ + q∘ũ²), ũ = u − b(T) on pose means,
// then attaches residuals, uncertainty, leave-one-pose-out error and the verdict.
// With estimate_floor the fit alternates with the REML estimate of the per-pose error floor σ_p
// (error_floor.hpp) until σ_p settles; a floor of 0 leaves the white-noise fit untouched.
//
// Known orientations (known, six-position) come from PoseWindow::gravity_dir or, when absent,
// from the nearest of ±x, ±y, ±z of the pose direction under an ellipsoid pre-fit; poses farther
// than canonical_max_angle_deg from every axis are left out of those fits (warning
// poses_not_canonical). Self-calibration starts from the ellipsoid fit.
#include "calib/solver/solve.hpp"

#include <fmt/format.h>

#include <chrono>
#include <cmath>
#include <limits>
#include <numbers>

#include "error_floor.hpp"
#include "steps.hpp"

namespace calib::solver {

namespace detail {
namespace {

bool needs_directions(Method m) {
  return m == Method::kKnown || m == Method::kSixPosition;
}

struct KnownDirections {
  std::vector<Eigen::Vector3d> dirs;
  std::vector<bool> canonical;  // false: no known orientation, left out of the fit
};

KnownDirections known_directions(const FitProblem& p, const SolveOptions& opt) {
  KnownDirections k;
  k.dirs.assign(p.poses.size(), Eigen::Vector3d::Zero());
  k.canonical.assign(p.poses.size(), true);
  bool all_given = true;
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (p.poses[i].gravity_dir)
      k.dirs[i] = p.poses[i].gravity_dir->stableNormalized();
    else
      all_given = false;
  }
  if (all_given) return k;
  FitProblem pre = p;
  pre.layout = ModelLayout::make(p.poses.size() >= 9 ? Model::kM9 : Model::kM6, false);
  pre.dtemp.assign(p.poses.size(), 0.0);
  auto theta = p.poses.size() >= 6 ? fit_ellipsoid(pre, pre.layout.k_count == 3)
                                   : Result<Eigen::VectorXd>(fail(ErrorCode::kInsufficientData, ""));
  const double cos_max = std::cos(opt.canonical_max_angle_deg * std::numbers::pi / 180.0);
  const std::vector<Eigen::Vector3d> est =
      theta ? directions_from(pre, *theta) : std::vector<Eigen::Vector3d>(p.poses.size(), Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < p.poses.size(); ++i) {
    if (p.poses[i].gravity_dir) continue;
    Eigen::Index axis = 0;
    est[i].cwiseAbs().maxCoeff(&axis);
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    c(axis) = est[i](axis) > 0 ? 1.0 : -1.0;
    k.canonical[i] = theta.has_value() && est[i].dot(c) >= cos_max;
    k.dirs[i] = k.canonical[i] ? c : est[i];
  }
  return k;
}

// Readable form of K: scale factors 1/‖row j of K⁻¹‖ and non-orthogonality (xy, xz, yz).
Eigen::Matrix<double, 6, 1> readable(const Eigen::Matrix3d& k) {
  // Rows of M = K⁻¹ are the sensitive axes (input units per m/s²) in the calibrated frame.
  const Eigen::Matrix3d m = k.inverse();
  Eigen::Matrix<double, 6, 1> v;
  for (int j = 0; j < 3; ++j) v(j) = 1.0 / m.row(j).norm();
  auto nonorth = [&](int a, int b) {
    const double c = m.row(a).normalized().dot(m.row(b).normalized());
    return 90.0 - std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  };
  v.tail<3>() << nonorth(0, 1), nonorth(0, 2), nonorth(1, 2);
  return v;
}

// Values and 1σ (first-order propagation of the K block of the covariance, central differences).
void fill_readable(const ModelLayout& l, CalibrationResult& r) {
  const Eigen::Matrix<double, 6, 1> v = readable(r.matrix);
  r.scale_factors = v.head<3>();
  r.misalignment_deg = v.tail<3>();
  const auto entries = l.k_entries();
  Eigen::MatrixXd jac(6, l.k_count);
  for (int e = 0; e < l.k_count; ++e) {
    const auto [row, col] = entries[static_cast<std::size_t>(e)];
    const double h = 1e-6 * std::max(std::abs(r.matrix(row, col)), r.matrix.diagonal().cwiseAbs().maxCoeff());
    Eigen::Matrix3d kp = r.matrix, km = r.matrix;
    kp(row, col) += h;
    km(row, col) -= h;
    jac.col(e) = (readable(kp) - readable(km)) / (2.0 * h);
  }
  if (r.covariance.rows() < l.k_count) return;
  const Eigen::MatrixXd c = jac * r.covariance.topLeftCorner(l.k_count, l.k_count) * jac.transpose();
  const Eigen::VectorXd sd = c.diagonal().cwiseMax(0.0).cwiseSqrt();
  r.scale_factors_std = sd.head<3>();
  r.misalignment_deg_std = sd.tail<3>();
}

double rms_before(std::span<const PoseWindow> poses, const SolveOptions& opt) {
  double mean_norm = 0.0;
  for (const auto& w : poses) mean_norm += (w.mean.array() - opt.nominal_offset_units).matrix().norm();
  mean_norm /= static_cast<double>(poses.size());
  const double k = opt.nominal_units_per_g > 0.0 ? opt.g_mps2 / opt.nominal_units_per_g
                                                 : (mean_norm > 0.0 ? opt.g_mps2 / mean_norm : 0.0);
  double s = 0.0;
  for (const auto& w : poses) {
    const double e = k * (w.mean.array() - opt.nominal_offset_units).matrix().norm() - opt.g_mps2;
    s += e * e;
  }
  return std::sqrt(s / static_cast<double>(poses.size()));
}

}  // namespace
}  // namespace detail

Result<CalibrationResult> solve(std::span<const PoseWindow> poses, const SolveOptions& opt) {
  using namespace detail;
  const auto t0 = std::chrono::steady_clock::now();
  if (auto ok = validate_inputs(poses, opt); !ok) return std::unexpected(ok.error());
  FitProblem p;
  p.layout = ModelLayout::make(opt.model, opt.temperature_terms);
  p.poses = poses;
  p.g_mps2 = opt.g_mps2;
  p.robust = opt.robust;
  double t_ref = 0.0;
  if (opt.temperature_terms) {
    if (std::isfinite(opt.ref_temp_c)) {
      t_ref = opt.ref_temp_c;
    } else {
      for (const auto& w : poses) t_ref += w.temp_c;
      t_ref /= static_cast<double>(poses.size());
    }
  }
  for (const auto& w : poses) {
    p.cov.push_back(regularised_cov(w, opt.quantum_units));
    p.dtemp.push_back(opt.temperature_terms ? w.temp_c - t_ref : 0.0);
  }

  std::vector<Eigen::Vector3d> dirs;
  int not_canonical = 0;
  if (needs_directions(opt.method)) {
    // Poses without a known orientation (no gravity_dir, not near a canonical axis) are left
    // out of the fit; their norm residual is still reported as an independent check.
    KnownDirections k = known_directions(p, opt);
    dirs = std::move(k.dirs);
    for (bool c : k.canonical) not_canonical += c ? 0 : 1;
    if (not_canonical > 0) p.use = k.canonical;
    const int used = p.used_count();
    const int needed = poses_needed(opt.method, p.layout);
    if (used < needed)
      return fail(ErrorCode::kInsufficientData,
                  fmt::format("{} of {} poses have a known orientation (gravity_dir, or within {:.0f}° of a "
                              "canonical axis); {} needs {}",
                              used, poses.size(), opt.canonical_max_angle_deg, method_name(opt.method), needed));
    if (direction_spread(dirs, p.use) < 0.01)
      return fail(ErrorCode::kInsufficientData, "the known orientations are (nearly) coplanar");
  }
  auto fit = run_method(p, opt, dirs, nullptr);
  if (!fit) return std::unexpected(fit.error());
  const bool known = needs_directions(opt.method);
  auto fit_use = [&](const FitOutput& f) {
    std::vector<bool> u(poses.size(), true);
    for (std::size_t i = 0; i < poses.size(); ++i) u[i] = (p.use.empty() || p.use[i]) && !f.outlier[i];
    return u;
  };
  if (opt.estimate_floor) {
    // Alternate REML floor and weighted fit until the floor settles (σ_p = 0: today's fit).
    for (int it = 0; it < 5; ++it) {
      const double t = reml_floor_var(residual_system(p, *fit, known, fit_use(*fit)));
      if (std::abs(t - p.floor_var) <= 1e-3 * std::max(t, p.floor_var)) break;
      p.floor_var = t;
      p.floor_theta = fit->theta;
      const Eigen::VectorXd start = fit->theta;
      auto refit = run_method(p, opt, dirs, &start);
      if (!refit) return std::unexpected(refit.error());
      fit = std::move(refit);
    }
  }

  CalibrationResult r;
  r.model = opt.model;
  r.method = opt.method;
  r.g_mps2 = opt.g_mps2;
  r.g_source = opt.g_source;
  r.orientations_known = needs_directions(opt.method);
  const ModelLayout& l = p.layout;
  r.matrix = k_matrix(l, fit->theta.data());
  r.bias = fit->theta.segment<3>(l.b_offset);
  r.has_quadratic = l.q_offset >= 0;
  if (r.has_quadratic) r.quadratic = fit->theta.segment<3>(l.q_offset);
  r.has_temperature = opt.temperature_terms;
  if (r.has_temperature) {
    r.bias_tc = fit->theta.segment<3>(l.btc_offset);
    r.scale_tc = fit->theta.segment<3>(l.stc_offset);
    r.ref_temp_c = t_ref;
  }
  r.parameter_names = l.names();
  r.iterations = fit->iterations;

  double ss = 0.0;
  int used = 0;
  for (std::size_t i = 0; i < poses.size(); ++i) {
    PoseResidual pr;
    pr.mean = poses[i].mean;
    pr.n = poses[i].n;
    pr.residual_mps2 = apply_model(l, fit->theta, poses[i].mean, p.dtemp[i]).norm() - opt.g_mps2;
    pr.outlier = fit->outlier[i];
    if (!pr.outlier && (p.use.empty() || p.use[i])) {
      ss += pr.residual_mps2 * pr.residual_mps2;
      ++used;
    }
    r.poses.push_back(pr);
  }
  r.rms_norm_error_after = std::sqrt(ss / std::max(used, 1));
  r.rms_norm_error_before = rms_before(poses, opt);
  attach_uncertainty(p, *fit, r.orientations_known, r);
  fill_readable(l, r);
  {
    // Outlier statistics with the robust floor (one bad pose cannot hide by inflating σ_p).
    const ResidualSystem sys = residual_system(p, *fit, known, fit_use(*fit));
    const std::vector<double> q = studentised_statistics(sys, robust_floor_var(sys));
    for (std::size_t k = 0; k < sys.pose.size(); ++k) r.poses[sys.pose[k]].z = std::sqrt(q[k]);
    r.outlier_z_bound = std::sqrt(outlier_bound(sys.block));
  }
  r.converged = fit->converged;
  r.tolerance_mg = opt.tolerance_mg;

  r.lopo_rms_mps2 =
      opt.compute_lopo ? leave_one_pose_out(p, opt, dirs, *fit) : std::numeric_limits<double>::quiet_NaN();
  attach_verdict(poses, opt, fit->directions, p.use, r);
  if (opt.advise_models && r.error_floor_significant && opt.compute_lopo) attach_model_advice(poses, opt, r);
  if (opt.advise_models) attach_simpler_model(poses, opt, r);
  if (not_canonical > 0)
    r.warnings.push_back({"poses_not_canonical",
                          fmt::format("{} pose(s) farther than {:.0f}° from every canonical axis were left out of "
                                      "the known-orientation fit (their |a|-g residual is still reported)",
                                      not_canonical, opt.canonical_max_angle_deg)});
  r.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace calib::solver
