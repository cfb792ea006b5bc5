// SPDX-License-Identifier: MIT
// Shared pieces of the offline commands (solve, compare): reading a recording into pose
// windows with the options the user gave, and the solver options derived from the units.
#pragma once

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <span>
#include <string>

#include "calib/result.hpp"
#include "calib/solver/solve.hpp"
#include "calib/solver/static_detector.hpp"
#include "calib/solver_io/csv_recording.hpp"

namespace calib::calibctl {

struct OfflineArgs {
  std::string file;
  std::string units = "auto";  // auto: from the header, else inferred from the still poses
  std::string format = "text";
  double g_mps2 = 0.0;  // 0 = not given
  double latitude_deg = std::numeric_limits<double>::quiet_NaN();
  double height_m = 0.0;
  bool robust = false;
  bool temperature = false;
  double nominal_units_per_g = 0.0;
  double nominal_offset = 0.0;
  double range_units = 0.0;
  double tolerance_mg = solver::kDefaultToleranceMg;
  double rate_hz = 0.0;  // > 0: sample times from the row number (no time column)
  solver::StaticDetectorOptions detector;
};

// Adds the options common to solve and compare.
void add_offline_options(CLI::App& cmd, OfflineArgs& a);

struct PreparedInput {
  std::vector<solver::PoseWindow> poses;
  solver::DetectionReport detection;
  solver::SolveOptions options;  // model/method left at defaults
  solver_io::CsvInfo csv;
  std::string units;         // counts, mps2 or g (resolved)
  std::string units_source;  // option, header or inferred
  std::string units_note;    // one sentence saying how the units were chosen
  double read_s = 0.0;
  double detect_s = 0.0;
};

Result<PreparedInput> prepare_input(const OfflineArgs& a);
// The detector's verdict folded into a solve's: `pose_saturated` for every still interval it
// dropped as saturated (solver::saturation_reasons); rejects.
void add_detection_reasons(solver::CalibrationResult& r, const PreparedInput& in);
// calibctl check (offline_check.cpp).
void add_offline_check_command(CLI::App& app, int& exit_code);
nlohmann::json detection_json(const PreparedInput& in);

// Text form of one result (parameters ± 1σ, CRLB, poses, verdict).
std::string format_result_text(const solver::CalibrationResult& r, const PreparedInput& in);
// The same from "a = K (u - b)" on: parameters, derived figures, poses, verdict (also
// `calibctl resolve`); poses are the windows the result was solved from, in its order.
std::string format_result_table(const solver::CalibrationResult& r, const std::string& units,
                                std::span<const solver::PoseWindow> poses);
// How the input was read (separator, header, time and acceleration units), one line each.
std::string format_input_text(const PreparedInput& in);

}  // namespace calib::calibctl
