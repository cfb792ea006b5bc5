// Offline input: CSV recording → static intervals → pose windows, plus the solver options
// implied by --units/--g/--latitude/--height/--nominal/--range (nominal scale 1 unit/g for
// g, 9.80665 for m/s²; counts have a quantisation step of 1).
#include <chrono>

#include "calib/solver/gravity.hpp"
#include "calib/solver_io/csv_recording.hpp"
#include "offline_common.hpp"

namespace calib::calibctl {

void add_offline_options(CLI::App& cmd, OfflineArgs& a) {
  cmd.add_option("file", a.file, "CSV recording: header with t_seconds (or t), ax, ay, az[, temp_c]")->required();
  cmd.add_option("--units", a.units, "input units: counts, mps2 or g")
      ->check(CLI::IsMember({"counts", "mps2", "g"}));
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
  cmd.add_option("--min-still-s", a.detector.min_still_s, "minimum still interval in s");
  cmd.add_option("--window-s", a.detector.window_s, "variance window in s");
  cmd.add_option("--threshold-multiplier", a.detector.threshold_multiplier, "still threshold / measured noise");
  cmd.add_option("--trim-s", a.detector.trim_s, "trimmed from both ends of every interval, in s");
}

Result<PreparedInput> prepare_input(const OfflineArgs& a) {
  PreparedInput in;
  solver::SolveOptions& o = in.options;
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
  o.robust = a.robust;
  o.temperature_terms = a.temperature;
  o.nominal_offset_units = a.nominal_offset;
  o.range_units = a.range_units;
  if (a.units == "g") o.nominal_units_per_g = 1.0;
  if (a.units == "mps2") o.nominal_units_per_g = solver::kStandardGravityMps2;
  if (a.units == "counts") o.quantum_units = 1.0;
  if (a.nominal_units_per_g > 0.0) o.nominal_units_per_g = a.nominal_units_per_g;

  const auto t0 = std::chrono::steady_clock::now();
  auto rec = solver_io::read_csv_recording(a.file);
  if (!rec) return std::unexpected(rec.error());
  if (a.temperature && rec->temp_c.empty())
    return fail(ErrorCode::kInvalidArgument, "--temperature needs a temp_c column");
  const auto t1 = std::chrono::steady_clock::now();
  solver::StaticDetectorOptions det = a.detector;
  det.range_units = a.range_units > 0.0 ? a.range_units + std::abs(a.nominal_offset) : 0.0;
  auto rep = solver::detect_static(*rec, det);
  if (!rep) return std::unexpected(rep.error());
  const auto t2 = std::chrono::steady_clock::now();
  in.read_s = std::chrono::duration<double>(t1 - t0).count();
  in.detect_s = std::chrono::duration<double>(t2 - t1).count();
  in.detection = *rep;
  in.poses = rep->poses;
  if (in.poses.empty())
    return fail(ErrorCode::kInsufficientData,
                "no still interval found: the recording never stands still" +
                    std::string(rep->saturated_intervals > 0 ? " (or every still part is saturated)" : ""));
  return in;
}

nlohmann::json detection_json(const PreparedInput& in) {
  return {{"still_poses", in.poses.size()},
          {"noise_variance", in.detection.noise_variance},
          {"threshold", in.detection.threshold},
          {"median_dt_s", in.detection.median_dt_s},
          {"gaps", in.detection.gaps},
          {"saturated_intervals", in.detection.saturated_intervals},
          {"read_s", in.read_s},
          {"detect_s", in.detect_s}};
}

}  // namespace calib::calibctl
