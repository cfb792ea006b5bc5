// solve(): runs one method for one model of a = K(T)·(ũ + q∘ũ²), ũ = u − b(T) on pose means,
// then attaches residuals, uncertainty, leave-one-pose-out error and the verdict.
//
// Known orientations (known, six-position) come from PoseWindow::gravity_dir or, when absent,
// from the nearest of ±x, ±y, ±z of the pose direction under an ellipsoid pre-fit; poses farther
// than canonical_max_angle_deg from every axis are left out of those fits (warning
// poses_not_canonical). Self-calibration starts from the ellipsoid fit.
#include "calib/solver/solve.hpp"

#include <chrono>
#include <cmath>
#include <fmt/format.h>
#include <limits>
#include <numbers>

#include "steps.hpp"

namespace calib::solver {

bool pair_is_valid(Model model, Method method, bool temperature) noexcept {
  switch (method) {
    case Method::kSixPosition: return (model == Model::kM6 || model == Model::kM12) && !temperature;
    case Method::kKnown: return true;
    case Method::kEllipsoid: return (model == Model::kM6 || model == Model::kM9) && !temperature;
    case Method::kAutocal:
    case Method::kMle: return !model_needs_known_orientation(model);
  }
  return false;
}

namespace detail {
namespace {

bool needs_directions(Method m) { return m == Method::kKnown || m == Method::kSixPosition; }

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
      k.dirs[i] = p.poses[i].gravity_dir->normalized();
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

void fill_readable(const Eigen::Matrix3d& k, CalibrationResult& r) {
  // Rows of M = K⁻¹ are the sensitive axes (input units per m/s²) in the calibrated frame.
  const Eigen::Matrix3d m = k.inverse();
  for (int j = 0; j < 3; ++j) r.scale_factors(j) = 1.0 / m.row(j).norm();
  auto nonorth = [&](int a, int b) {
    const double c = m.row(a).normalized().dot(m.row(b).normalized());
    return 90.0 - std::acos(std::clamp(c, -1.0, 1.0)) * 180.0 / std::numbers::pi;
  };
  r.misalignment_deg = Eigen::Vector3d(nonorth(0, 1), nonorth(0, 2), nonorth(1, 2));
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
  fill_readable(r.matrix, r);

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

  r.lopo_rms_mps2 = opt.compute_lopo ? leave_one_pose_out(p, opt, dirs, *fit)
                                     : std::numeric_limits<double>::quiet_NaN();
  attach_verdict(poses, opt, fit->directions, p.use, r);
  if (not_canonical > 0)
    r.warnings.push_back({"poses_not_canonical",
                          fmt::format("{} pose(s) farther than {:.0f}° from every canonical axis were left out of "
                                      "the known-orientation fit (their |a|-g residual is still reported)",
                                      not_canonical, opt.canonical_max_angle_deg)});
  r.solve_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return r;
}

}  // namespace calib::solver
