// Acceptance verdict: a calibration is accepted only when every check passes; each failed
// check adds a machine-readable reason {code, detail}:
//   non_finite, covariance_unavailable, no_redundancy, residual_rms_high
//   (RMS(‖a‖−g) > residual_k · predicted-from-noise + residual_allowance_mps2),
//   scale_implausible (|K_jj/(g/nominal) − 1| > scale_tolerance, nominal known),
//   offset_implausible (|b − nominal_offset| > max_offset_fraction · range, range known),
//   pose_saturated (a pose mean within 2 % of full scale), pose_coverage_insufficient (no pose
//   within 60° of one of ±x, ±y, ±z), ill_conditioned (normalised condition > max_condition).
// Warnings (do not reject): low_redundancy (ν < 3), outlier_poses.
#include <cmath>
#include <fmt/format.h>

#include "steps.hpp"

namespace calib::solver::detail {

void attach_verdict(std::span<const PoseWindow> poses, const SolveOptions& opt,
                    const std::vector<Eigen::Vector3d>& dirs, const std::vector<bool>& use,
                    CalibrationResult& r) {
  auto reject = [&](std::string code, std::string detail) { r.reasons.push_back({std::move(code), std::move(detail)}); };
  if (!r.matrix.allFinite() || !r.bias.allFinite() || !r.quadratic.allFinite() || !r.bias_tc.allFinite() ||
      !r.scale_tc.allFinite() || !std::isfinite(r.rms_norm_error_after))
    reject("non_finite", "the solution has non-finite values");
  if (!r.matrix_std.allFinite() || !r.bias_std.allFinite())
    reject("covariance_unavailable", "the Fisher information is singular: parameters are not identifiable from these poses");
  if (r.redundancy <= 0)
    reject("no_redundancy", fmt::format("{} equations for {} parameters: the residuals cannot check the fit",
                                        r.redundancy + static_cast<int>(r.parameter_names.size()),
                                        r.parameter_names.size()));
  else if (r.redundancy < 3)
    r.warnings.push_back({"low_redundancy", fmt::format("only {} more equations than parameters; the "
                                                        "uncertainty is wide and the residual check weak",
                                                        r.redundancy)});
  r.residual_threshold_mps2 = opt.residual_k * r.predicted_rms_mps2 + opt.residual_allowance_mps2;
  if (std::isfinite(r.rms_norm_error_after) && r.rms_norm_error_after > r.residual_threshold_mps2)
    reject("residual_rms_high",
           fmt::format("RMS(|a|-g) {:.3g} m/s² > threshold {:.3g} (= {} x predicted {:.3g} + allowance {:.3g})",
                       r.rms_norm_error_after, r.residual_threshold_mps2, opt.residual_k, r.predicted_rms_mps2,
                       opt.residual_allowance_mps2));
  if (opt.nominal_units_per_g > 0.0) {
    const double nominal = r.g_mps2 / opt.nominal_units_per_g;  // m/s² per input unit
    for (int j = 0; j < 3; ++j) {
      const double ratio = r.scale_factors(j) / nominal;
      if (!(std::abs(ratio - 1.0) <= opt.scale_tolerance))
        reject("scale_implausible", fmt::format("axis {} scale is {:.3f} x nominal (allowed ±{:.0f} %)",
                                                "xyz"[j], ratio, 100.0 * opt.scale_tolerance));
    }
  }
  if (opt.range_units > 0.0) {
    for (int j = 0; j < 3; ++j) {
      const double off = std::abs(r.bias(j) - opt.nominal_offset_units);
      if (!(off <= opt.max_offset_fraction * opt.range_units))
        reject("offset_implausible", fmt::format("axis {} offset {:.4g} is more than {:.0f} % of the range {:.4g}",
                                                 "xyz"[j], r.bias(j) - opt.nominal_offset_units,
                                                 100.0 * opt.max_offset_fraction, opt.range_units));
    }
    for (std::size_t i = 0; i < poses.size(); ++i)
      for (int j = 0; j < 3; ++j)
        if (std::abs(poses[i].mean(j) - opt.nominal_offset_units) >= 0.98 * opt.range_units)
          reject("pose_saturated", fmt::format("pose {} axis {} is at full scale", i, "xyz"[j]));
  }
  std::string missing;
  for (int j = 0; j < 3; ++j)
    for (double sign : {1.0, -1.0}) {
      bool seen = false;
      for (std::size_t i = 0; i < dirs.size(); ++i) {
        if ((r.poses.size() > i && r.poses[i].outlier) || (!use.empty() && !use[i])) continue;
        seen = seen || sign * dirs[i](j) >= 0.5;
      }
      if (!seen) missing += fmt::format("{}{} ", sign > 0 ? '+' : '-', "xyz"[j]);
    }
  if (!missing.empty())
    reject("pose_coverage_insufficient", "no pose within 60° of: " + missing);
  if (!(r.condition_number <= opt.max_condition))
    reject("ill_conditioned", fmt::format("normalised condition number {:.3g} > {:.3g}", r.condition_number,
                                          opt.max_condition));
  int outliers = 0;
  for (const auto& p : r.poses) outliers += p.outlier ? 1 : 0;
  if (outliers > 0)
    r.warnings.push_back({"outlier_poses", fmt::format("{} pose(s) flagged by the robust loss and left out "
                                                       "of the residual and uncertainty", outliers)});
  r.accepted = r.reasons.empty();
}

}  // namespace calib::solver::detail
