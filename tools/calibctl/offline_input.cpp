// SPDX-License-Identifier: MIT
// Offline input: CSV recording → static intervals → pose windows, plus the solver options
// implied by --units/--g/--latitude/--height/--nominal/--range/--tolerance-mg (nominal scale
// 1 unit/g for g, 9.80665 for m/s²; counts have a quantisation step of 1).
// Units are never a silent default: --units, else the unit the header states, else inferred
// from the still poses' median |u − nominal offset| (≈ 1 → g, ≈ 9.8 → m/s², otherwise counts),
// and the choice is reported (text: the "input:" lines; JSON: units_source, units_note).
#include <fmt/format.h>

#include <algorithm>
#include <chrono>

#include "calib/solver/gravity.hpp"
#include "offline_common.hpp"

namespace calib::calibctl {

void add_offline_options(CLI::App& cmd, OfflineArgs& a) {
  cmd.add_option("file", a.file,
                 "recording: delimited text (, ; tab or spaces) with time and ax, ay, az columns (header optional)")
      ->required();
  cmd.add_option("--units", a.units, "input units: counts, mps2, g, or auto (header, else inferred; default)")
      ->check(CLI::IsMember({"auto", "counts", "mps2", "g"}));
  cmd.add_option("--format", a.format, "output: text or json")->check(CLI::IsMember({"text", "json"}));
  auto* g = cmd.add_option("--g", a.g_mps2, "local gravity in m/s² (default 9.80665, labelled as default)");
  auto* lat = cmd.add_option("--latitude", a.latitude_deg, "latitude in degrees: g from WGS-84 normal gravity");
  cmd.add_option("--height", a.height_m, "height above the ellipsoid in m (with --latitude)")->needs(lat);
  g->excludes(lat);
  cmd.add_flag("--robust", a.robust, "Cauchy loss (autocal): flag outlier poses instead of failing");
  cmd.add_flag("--temperature", a.temperature, "add the +t temperature terms (needs temp_c)");
  cmd.add_option("--nominal", a.nominal_units_per_g, "nominal sensitivity in input units per g (plausibility check)");
  cmd.add_option("--nominal-offset", a.nominal_offset, "nominal zero in input units (e.g. 32768 for unsigned ADCs)");
  cmd.add_option("--range", a.range_units, "full scale in input units (saturation and offset checks)");
  cmd.add_option("--tolerance-mg", a.tolerance_mg,
                 "reject when the predicted worst-direction 1-sigma output error exceeds this (mg, default 5)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--rate", a.rate_hz, "sample rate in Hz: times from the row number (file without a time column)")
      ->check(CLI::PositiveNumber);
  cmd.add_option("--min-still-s", a.detector.min_still_s, "minimum still interval in s");
  cmd.add_option("--window-s", a.detector.window_s, "variance window in s");
  cmd.add_option("--threshold-multiplier", a.detector.threshold_multiplier, "still threshold / measured noise");
  cmd.add_option("--trim-s", a.detector.trim_s, "trimmed from both ends of every interval, in s");
}

namespace {

Result<void> set_gravity(const OfflineArgs& a, solver::SolveOptions& o) {
  if (a.g_mps2 > 0.0) {
    o.g_mps2 = a.g_mps2;
    o.g_source = "given";
  } else if (std::isfinite(a.latitude_deg)) {
    auto g = solver::wgs84_gravity_mps2(a.latitude_deg, a.height_m);
    if (!g) return std::unexpected(g.error());
    o.g_mps2 = *g;
    o.g_source = "wgs84";
  } else {
    o.g_mps2 = solver::kStandardGravityMps2;
    o.g_source = "default";
  }
  return {};
}

// Median |mean − offset| of the still poses.
double median_norm(const std::vector<solver::PoseWindow>& poses, double offset) {
  std::vector<double> v;
  for (const auto& p : poses) v.push_back((p.mean.array() - offset).matrix().norm());
  std::nth_element(v.begin(), v.begin() + static_cast<long>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

void resolve_units(const OfflineArgs& a, PreparedInput& in) {
  if (a.units != "auto") {
    in.units = a.units;
    in.units_source = "option";
    in.units_note = fmt::format("{} (--units)", a.units);
  } else if (!in.csv.accel_unit.empty()) {
    in.units = in.csv.accel_unit;
    in.units_source = "header";
    in.units_note = fmt::format("{} (from the header{})", in.units, in.csv.accel_from_mg ? ", mg divided by 1000" : "");
  } else {
    const double m = median_norm(in.poses, a.nominal_offset);
    in.units_source = "inferred";
    if (a.nominal_units_per_g > 0.0) {
      in.units = "counts";
      in.units_note = "counts (inferred: --nominal given)";
    } else if (m > 0.85 && m < 1.15) {
      in.units = "g";
    } else if (m > 8.3 && m < 11.3) {
      in.units = "mps2";
    } else {
      in.units = "counts";
    }
    if (in.units_note.empty())
      in.units_note =
          fmt::format("{} (inferred: median |u| of the still poses is {:.4g}{}; give --units to override)", in.units, m,
                      in.units == "counts" ? ", neither about 1 (g) nor about 9.8 (m/s²)" : "");
  }
  solver::SolveOptions& o = in.options;
  if (in.units == "g") o.nominal_units_per_g = 1.0;
  if (in.units == "mps2") o.nominal_units_per_g = solver::kStandardGravityMps2;
  if (in.units == "counts") o.quantum_units = 1.0;
  if (a.nominal_units_per_g > 0.0) o.nominal_units_per_g = a.nominal_units_per_g;
}

}  // namespace

Result<PreparedInput> prepare_input(const OfflineArgs& a) {
  PreparedInput in;
  solver::SolveOptions& o = in.options;
  if (auto ok = set_gravity(a, o); !ok) return std::unexpected(ok.error());
  o.robust = a.robust;
  o.temperature_terms = a.temperature;
  o.nominal_offset_units = a.nominal_offset;
  o.range_units = a.range_units;
  o.tolerance_mg = a.tolerance_mg;

  const auto t0 = std::chrono::steady_clock::now();
  solver_io::CsvOptions csv_opt;
  csv_opt.rate_hz = a.rate_hz;
  auto csv = solver_io::read_csv(a.file, csv_opt);
  if (!csv) return std::unexpected(csv.error());
  in.csv = csv->info;
  if (a.temperature && csv->rec.temp_c.empty())
    return fail(ErrorCode::kInvalidArgument, "--temperature needs a temperature column (temp_c)");
  const auto t1 = std::chrono::steady_clock::now();
  solver::StaticDetectorOptions det = a.detector;
  det.range_units = a.range_units > 0.0 ? a.range_units + std::abs(a.nominal_offset) : 0.0;
  auto rep = solver::detect_static(csv->rec, det);
  if (!rep) return std::unexpected(rep.error());
  const auto t2 = std::chrono::steady_clock::now();
  in.read_s = std::chrono::duration<double>(t1 - t0).count();
  in.detect_s = std::chrono::duration<double>(t2 - t1).count();
  in.poses = std::move(rep->poses);
  rep->poses.clear();
  in.detection = std::move(*rep);
  if (in.poses.empty())
    return fail(ErrorCode::kInsufficientData,
                "no still interval found: the recording never stands still" +
                    std::string(in.detection.saturated_intervals > 0 ? " (or every still part is saturated)" : ""));
  resolve_units(a, in);
  return in;
}

void add_detection_reasons(solver::CalibrationResult& r, const PreparedInput& in) {
  for (auto& reason : solver::saturation_reasons(in.detection)) r.reasons.push_back(std::move(reason));
  r.accepted = r.accepted && in.detection.saturated.empty();
}

nlohmann::json detection_json(const PreparedInput& in) {
  const auto& d = in.detection;
  const std::string sep = in.csv.separator == '\t'  ? "tab"
                          : in.csv.separator == ' ' ? "whitespace"
                                                    : std::string(1, in.csv.separator);
  return {{"still_poses", in.poses.size()},
          {"noise_variance", d.noise_variance},
          {"threshold", d.threshold},
          {"median_dt_s", d.median_dt_s},
          {"mean_dt_s", d.mean_dt_s},
          {"gaps", d.gaps},
          {"saturated_intervals", d.saturated_intervals},
          {"tilted_intervals", d.tilted_intervals},
          {"rows", d.rows},
          {"distinct_samples", d.distinct},
          {"repeat_factor", d.repeat_factor},
          {"update_rate_hz", d.update_rate_hz},
          {"separator", sep},
          {"header", in.csv.has_header},
          {"time_unit", in.csv.time_unit},
          {"time_unit_source", in.csv.time_unit_source},
          {"units_source", in.units_source},
          {"units_note", in.units_note},
          {"read_s", in.read_s},
          {"detect_s", in.detect_s}};
}

std::string format_input_text(const PreparedInput& in) {
  const auto& d = in.detection;
  const auto& c = in.csv;
  std::string s;
  const std::string sep = c.separator == '\t'  ? "tab"
                          : c.separator == ' ' ? "whitespace"
                                               : fmt::format("'{}'", c.separator);
  s += fmt::format("input: {} separated, {}{}; time {}\n", sep,
                   c.has_header ? fmt::format("header on line {}", c.header_line) : std::string("no header"),
                   c.metadata_lines > 0 ? fmt::format(" after {} metadata line(s)", c.metadata_lines) : "",
                   c.time_unit_source == "rate"     ? fmt::format("from the row number at {:.6g} Hz", c.rate_hz)
                   : c.time_unit_source == "header" ? fmt::format("in {} (from the header)", c.time_unit)
                                                    : fmt::format("in {} (inferred from the spacing)", c.time_unit));
  s += fmt::format("input: units {}\n", in.units_note);
  s += fmt::format(
      "input: {} rows, {} distinct samples{}, {:.4g} Hz (median spacing {:.3g} ms, typical {:.3g} ms), "
      "{} gap(s)\n",
      d.rows, d.distinct,
      d.repeat_factor > 1.0 ? fmt::format(" (rows repeat {:.2f}x: the logger outruns the sensor; "
                                          "repeats collapsed)",
                                          d.repeat_factor)
                            : "",
      d.update_rate_hz, 1e3 * d.median_dt_s, 1e3 * d.mean_dt_s, d.gaps);
  return s;
}

}  // namespace calib::calibctl
