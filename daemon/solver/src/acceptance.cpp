// SPDX-License-Identifier: MIT
// Acceptance verdict: reject only a result that is unusable. Each failed check adds a
// machine-readable reason {code, detail}:
//   non_finite, not_converged (the iterative fit hit its iteration limit),
//   covariance_unavailable (singular information: unidentifiable), no_redundancy,
//   ill_conditioned (normalised condition > max_condition), pose_coverage_insufficient (no pose
//   within 60° of one of ±x, ±y, ±z), pose_saturated (a pose mean within 2 % of full scale),
//   scale_implausible (|K_jj/(g/nominal) − 1| > scale_tolerance, nominal known),
//   offset_implausible (|b − nominal_offset| > max_offset_fraction · range, range known),
//   pose_outlier (externally studentised residual beyond the 1e-6 χ² bound with the robust floor:
//   a pose that moved, was tapped or carries a wrong orientation label),
//   predicted_error_high (worst-direction 1σ output error, incl. σ_p, above tolerance_mg).
// Residuals above the white noise do not reject: they are the warning residual_above_noise, with
// the floor σ_p the fit estimated and used. Other warnings: low_redundancy (ν < 3), outlier_poses
// (robust loss), poses_not_canonical (solve.cpp), richer_model (model_advice.cpp).
#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <numbers>

#include "steps.hpp"

namespace calib::solver::detail {

namespace {

// The predicted_error_high sentence: the figures, where the error is worst and how far the
// nearest pose is from there, and — when one non-orthogonality alone is too uncertain for the
// tolerance (the poses do not determine that misalignment, e.g. no pose between +x and +y) —
// which one and what to do.
std::string predicted_error_detail(const CalibrationResult& r, const SolveOptions& opt,
                                   const std::vector<Eigen::Vector3d>& dirs, const std::vector<bool>& use) {
  std::string s = fmt::format(
      "predicted calibrated-output error {:.3g} mg (1 sigma, worst direction, incl. the floor sigma_p = {:.3g} mg) "
      "exceeds the tolerance {:.3g} mg",
      r.predicted_error_mg, r.error_floor_mg, opt.tolerance_mg);
  const int axis_pair = undetermined_misalignment(r, opt.tolerance_mg);
  static constexpr const char* kPairs[] = {"xy", "xz", "yz"};
  if (axis_pair >= 0)
    return s + fmt::format(
                   ": these poses do not determine the {} non-orthogonality ({:.2f} +- {:.2f} deg, {:.3g} mg at 1 g). "
                   "Add poses between the {} and {} axes (tilted about 45 deg between them, both signs), or fit a "
                   "model without misalignment terms (--model m6) if the axes' misalignment does not matter",
                   kPairs[axis_pair], r.misalignment_deg(axis_pair), r.misalignment_deg_std(axis_pair),
                   1e3 * std::sin(r.misalignment_deg_std(axis_pair) * std::numbers::pi / 180.0), kPairs[axis_pair][0],
                   kPairs[axis_pair][1]);
  const Eigen::Vector3d& w = r.predicted_error_direction;
  if (w.squaredNorm() > 0.5) {
    double nearest = 180.0;
    for (std::size_t i = 0; i < dirs.size(); ++i)
      if (i >= use.size() || use[i])
        nearest =
            std::min(nearest, std::acos(std::clamp(dirs[i].normalized().dot(w), -1.0, 1.0)) * 180.0 / std::numbers::pi);
    s += fmt::format("; it is largest with gravity along ({:+.2f}, {:+.2f}, {:+.2f}), {:.0f} deg from the nearest pose",
                     w(0), w(1), w(2), nearest);
  }
  return s + ": add poses near that direction, lengthen them, or use a model that fits (see warnings)";
}

}  // namespace

int undetermined_misalignment(const CalibrationResult& r, double tolerance_mg) {
  int pair = 0;
  for (int k = 1; k < 3; ++k)
    if (r.misalignment_deg_std(k) > r.misalignment_deg_std(pair)) pair = k;
  const double mg = 1e3 * std::sin(r.misalignment_deg_std(pair) * std::numbers::pi / 180.0);
  return std::isfinite(mg) && mg > tolerance_mg ? pair : -1;
}

void attach_verdict(std::span<const PoseWindow> poses, const SolveOptions& opt,
                    const std::vector<Eigen::Vector3d>& dirs, const std::vector<bool>& use, CalibrationResult& r) {
  auto reject = [&](std::string code, std::string detail) {
    r.reasons.push_back({std::move(code), std::move(detail)});
  };
  if (!r.matrix.allFinite() || !r.bias.allFinite() || !r.quadratic.allFinite() || !r.bias_tc.allFinite() ||
      !r.scale_tc.allFinite() || !std::isfinite(r.rms_norm_error_after))
    reject("non_finite", "the solution has non-finite values");
  if (!r.converged)
    reject("not_converged", fmt::format("the fit stopped after {} iterations without converging", r.iterations));
  if (!r.matrix_std.allFinite() || !r.bias_std.allFinite())
    reject("covariance_unavailable",
           "the Fisher information is singular: parameters are not identifiable from these poses");
  if (r.redundancy <= 0)
    reject("no_redundancy",
           fmt::format("{} equations for {} parameters: the residuals cannot check the fit",
                       r.redundancy + static_cast<int>(r.parameter_names.size()), r.parameter_names.size()));
  else if (r.redundancy < 3)
    r.warnings.push_back({"low_redundancy", fmt::format("only {} more equations than parameters; the "
                                                        "uncertainty is wide and the residual check weak",
                                                        r.redundancy)});
  r.residual_threshold_mps2 = opt.residual_k * r.predicted_rms_mps2 + opt.residual_allowance_mps2;
  if (r.error_floor_significant)
    r.warnings.push_back(
        {"residual_above_noise",
         fmt::format("RMS(|a|-g) {:.3g} mg is above the {:.3g} mg the white noise explains: each pose carries an "
                     "error floor of sigma_p = {:.3g} mg (drift, nonlinearity, fixture or hand). The poses are "
                     "weighted by 1/(sigma^2/n + sigma_p^2) and every 1 sigma includes it",
                     r.rms_norm_error_after / kMgMps2, r.predicted_rms_mps2 / kMgMps2, r.error_floor_mg)});
  if (!std::isfinite(r.predicted_error_mg) || r.predicted_error_mg > opt.tolerance_mg)
    reject("predicted_error_high", predicted_error_detail(r, opt, dirs, use));
  std::string bad;
  int n_bad = 0;
  for (std::size_t i = 0; i < r.poses.size(); ++i) {
    const auto& pr = r.poses[i];
    if (pr.outlier || !(pr.z > r.outlier_z_bound)) continue;
    if (n_bad++ < 5)
      bad += fmt::format("{}pose {} ({:.2f}-{:.2f} s, |a|-g {:.3g} mg, {:.1f} sigma)", bad.empty() ? "" : ", ", i,
                         i < poses.size() ? poses[i].t_start_s : 0.0, i < poses.size() ? poses[i].t_end_s : 0.0,
                         pr.residual_mps2 / kMgMps2, pr.z);
  }
  if (n_bad > 0)
    reject("pose_outlier",
           fmt::format("{} pose(s) beyond the robust bound of {:.1f} sigma: {}{}: the sensor moved or was tapped "
                       "during the pose, or its orientation label is wrong; redo the pose or use --robust",
                       n_bad, r.outlier_z_bound, bad, n_bad > 5 ? ", ..." : ""));
  if (opt.nominal_units_per_g > 0.0) {
    const double nominal = r.g_mps2 / opt.nominal_units_per_g;  // m/s² per input unit
    for (int j = 0; j < 3; ++j) {
      const double ratio = r.scale_factors(j) / nominal;
      if (!(std::abs(ratio - 1.0) <= opt.scale_tolerance))
        reject("scale_implausible", fmt::format("axis {} scale is {:.3f} x nominal (allowed ±{:.0f} %)", "xyz"[j],
                                                ratio, 100.0 * opt.scale_tolerance));
    }
  }
  if (opt.range_units > 0.0) {
    for (int j = 0; j < 3; ++j) {
      const double off = std::abs(r.bias(j) - opt.nominal_offset_units);
      if (!(off <= opt.max_offset_fraction * opt.range_units))
        reject("offset_implausible",
               fmt::format("axis {} offset {:.4g} is more than {:.0f} % of the range {:.4g}", "xyz"[j],
                           r.bias(j) - opt.nominal_offset_units, 100.0 * opt.max_offset_fraction, opt.range_units));
    }
    for (std::size_t i = 0; i < poses.size(); ++i)
      for (int j = 0; j < 3; ++j)
        if (std::abs(poses[i].mean(j) - opt.nominal_offset_units) >= 0.98 * opt.range_units)
          reject("pose_saturated", fmt::format("pose {} axis {} is at full scale", i, "xyz"[j]));
  }
  std::string missing;  // pose_coverage_insufficient
  for (int j = 0; j < 3; ++j)
    for (double sign : {1.0, -1.0}) {
      bool seen = false;
      for (std::size_t i = 0; i < dirs.size(); ++i) {
        if ((r.poses.size() > i && r.poses[i].outlier) || (!use.empty() && !use[i])) continue;
        seen = seen || sign * dirs[i](j) >= 0.5;
      }
      if (!seen) missing += fmt::format("{}{} ", sign > 0 ? '+' : '-', "xyz"[j]);
    }
  if (!missing.empty()) reject("pose_coverage_insufficient", "no pose within 60° of: " + missing);
  if (!(r.condition_number <= opt.max_condition))
    reject("ill_conditioned",
           fmt::format("normalised condition number {:.3g} > {:.3g}", r.condition_number, opt.max_condition));
  int outliers = 0;
  for (const auto& p : r.poses) outliers += p.outlier ? 1 : 0;
  if (outliers > 0)
    r.warnings.push_back({"outlier_poses", fmt::format("{} pose(s) flagged by the robust loss and left out "
                                                       "of the residual and uncertainty",
                                                       outliers)});
  r.accepted = r.reasons.empty();
}

}  // namespace calib::solver::detail
