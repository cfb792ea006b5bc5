// SPDX-License-Identifier: MIT
// Text form of a calibration result for `calibctl solve --format text` (and resolve): how the input was read,
// parameters ± 1σ with the Cramér–Rao 1σ bound beside them, derived figures ± 1σ, per-pose
// residuals and studentised z, error floor, predicted error, verdict, reasons and warnings.
#include <fmt/format.h>

#include "offline_common.hpp"

namespace calib::calibctl {

std::string format_result_text(const solver::CalibrationResult& r, const PreparedInput& in) {
  const std::string& units = in.units;
  std::string s = format_input_text(in);
  s += fmt::format("model {}{}  method {}  g = {:.6f} m/s² ({}{})\n", solver::model_name(r.model),
                   r.has_temperature ? "+t" : "", solver::method_name(r.method), r.g_mps2, r.g_source,
                   r.g_source == "default" ? ": standard gravity, give --g or --latitude" : "");
  s += fmt::format("{} still poses (noise var {:.4g} {}², threshold {:.4g}, {} gaps, {} saturated dropped)\n",
                   in.poses.size(), in.detection.noise_variance, units, in.detection.threshold, in.detection.gaps,
                   in.detection.saturated_intervals);
  return s + format_result_table(r, units, in.poses);
}

std::string format_result_table(const solver::CalibrationResult& r, const std::string& units,
                                std::span<const solver::PoseWindow> poses) {
  std::string s = fmt::format("a = K (u - b), u in {}, a in m/s²\n", units);
  s += fmt::format("{:<10} {:>16} {:>12} {:>12}\n", "parameter", "value", "1 sigma", "CRLB 1s");
  for (int rr = 0; rr < 3; ++rr)
    for (int c = 0; c < 3; ++c)
      if (r.matrix(rr, c) != 0.0 || r.matrix_std(rr, c) != 0.0)
        s += fmt::format("K{}{:<8} {:>16.8g} {:>12.3g} {:>12.3g}\n", rr, c, r.matrix(rr, c), r.matrix_std(rr, c),
                         r.matrix_crlb(rr, c));
  for (int j = 0; j < 3; ++j)
    s += fmt::format("b{:<9} {:>16.8g} {:>12.3g} {:>12.3g}\n", j, r.bias(j), r.bias_std(j), r.bias_crlb(j));
  if (r.has_quadratic)
    for (int j = 0; j < 3; ++j)
      s += fmt::format("q{:<9} {:>16.6g} {:>12.3g} {:>12.3g}\n", j, r.quadratic(j), r.quadratic_std(j),
                       r.quadratic_crlb(j));
  if (r.has_temperature) {
    for (int j = 0; j < 3; ++j)
      s += fmt::format("bias_tc{:<3} {:>16.6g} {:>12.3g} {:>12.3g}\n", j, r.bias_tc(j), r.bias_tc_std(j),
                       r.bias_tc_crlb(j));
    for (int j = 0; j < 3; ++j)
      s += fmt::format("scale_tc{:<2} {:>16.6g} {:>12.3g} {:>12.3g}\n", j, r.scale_tc(j), r.scale_tc_std(j),
                       r.scale_tc_crlb(j));
    s += fmt::format("T0 = {:.2f} °C\n", r.ref_temp_c);
  }
  s += "scale factors (m/s² per unit):";
  for (int j = 0; j < 3; ++j) s += fmt::format("  {:.8g} ± {:.2g}", r.scale_factors(j), r.scale_factors_std(j));
  s += "\nnon-orthogonality xy xz yz (deg):";
  for (int j = 0; j < 3; ++j) s += fmt::format("  {:.4f} ± {:.4f}", r.misalignment_deg(j), r.misalignment_deg_std(j));
  s += "\n";
  s += fmt::format("{:>4} {:>9} {:>9} {:>6} {:>12} {:>7}\n", "pose", "t0 s", "t1 s", "n", "|a|-g m/s²", "z");
  for (std::size_t i = 0; i < r.poses.size() && i < poses.size(); ++i)
    s += fmt::format("{:>4} {:>9.2f} {:>9.2f} {:>6} {:>12.5f} {:>7.2f}{}\n", i, poses[i].t_start_s, poses[i].t_end_s,
                     r.poses[i].n, r.poses[i].residual_mps2, r.poses[i].z,
                     r.poses[i].outlier                 ? "  outlier (robust loss)"
                     : r.poses[i].z > r.outlier_z_bound ? "  OUTLIER"
                                                        : "");
  s += fmt::format("RMS(|a|-g): before {:.5g}  after {:.5g}  leave-one-pose-out {:.5g}  predicted {:.3g} m/s²\n",
                   r.rms_norm_error_before, r.rms_norm_error_after, r.lopo_rms_mps2, r.predicted_rms_mps2);
  s += fmt::format("condition {:.3g}  chi2 scale {:.3g}  redundancy {}  iterations {}\n", r.condition_number,
                   r.chi2_scale, r.redundancy, r.iterations);
  s += fmt::format(
      "error floor sigma_p {:.3g} mg per pose{}  predicted output error {:.3g} mg (1 sigma, worst "
      "direction)  tolerance {:.3g} mg\n",
      r.error_floor_mg, r.error_floor_significant ? " (above the white noise)" : "", r.predicted_error_mg,
      r.tolerance_mg);
  s += fmt::format("verdict: {}\n", r.accepted ? "ACCEPTED" : "REJECTED");
  for (const auto& x : r.reasons) s += fmt::format("  reason {}: {}\n", x.code, x.detail);
  for (const auto& x : r.warnings) s += fmt::format("  warning {}: {}\n", x.code, x.detail);
  return s;
}

}  // namespace calib::calibctl
