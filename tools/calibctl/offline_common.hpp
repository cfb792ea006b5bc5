// Shared pieces of the offline commands (solve, compare): reading a recording into pose
// windows with the options the user gave, and the solver options derived from the units.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/result.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"

namespace calib::calibctl {

struct OfflineArgs {
  std::string file;
  std::string units = "counts";
  std::string format = "text";
  double g_mps2 = 0.0;  // 0 = not given
  double latitude_deg = std::numeric_limits<double>::quiet_NaN();
  double height_m = 0.0;
  bool robust = false;
  bool temperature = false;
  double nominal_units_per_g = 0.0;
  double nominal_offset = 0.0;
  double range_units = 0.0;
  solver::StaticDetectorOptions detector;
};

// Adds the options common to solve and compare.
void add_offline_options(CLI::App& cmd, OfflineArgs& a);

struct PreparedInput {
  std::vector<solver::PoseWindow> poses;
  solver::DetectionReport detection;
  solver::SolveOptions options;  // model/method left at defaults
  double read_s = 0.0;
  double detect_s = 0.0;
};

Result<PreparedInput> prepare_input(const OfflineArgs& a);
nlohmann::json detection_json(const PreparedInput& in);

// Text form of one result (parameters ± 1σ, CRLB, poses, verdict).
std::string format_result_text(const solver::CalibrationResult& r, const PreparedInput& in,
                               const std::string& units);

}  // namespace calib::calibctl
