// SPDX-License-Identifier: MIT
// The numbers behind `calibctl report`, computed from what the daemon returns (the Export
// document, DeviceHistory): per pose ‖a‖ − g before and after calibration and the per-axis
// residual, the pose directions on an equal-area projection, and each parameter's values
// over the device's sessions. Pure functions of JSON; no I/O.
//
// Model (docs/solver-json.md):  a = K · (ũ + q∘ũ²),  ũ = u − b  (temperature terms are taken at
// T0, i.e. left out). "Before" uses the nominal scale k₀ = g / nominal sensitivity when the
// daemon knows the device, else g / mean ‖u‖ (the solver's rms_norm_error_before rule).
// Per-axis residual: a − g·d with d the plan's gravity direction when the method knows the
// orientations, else d = a/‖a‖ (then only the norm error, split along a).
#pragma once

#include <Eigen/Core>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace calib::calibctl::report {

struct PosePoint {
  int index = 0;                  // plan pose index (0-based)
  std::string label;              // plan label, e.g. "+Z up"
  Eigen::Vector3d mean_units;     // raw pose mean, input units
  Eigen::Vector3d direction;      // calibrated a / ‖a‖
  double before_mps2 = 0.0;       // ‖k₀·u‖ − g
  double after_mps2 = 0.0;        // ‖a‖ − g
  Eigen::Vector3d axis_residual;  // a − g·d, m/s²
  bool outlier = false;           // the solver flagged it
};

struct PoseAnalysis {
  std::vector<PosePoint> poses;
  std::string before_scale_source;   // "nominal sensitivity" or "mean norm of the poses"
  bool axis_residual_known = false;  // true: against the plan direction; false: along a
};

// a = K·(ũ + q∘ũ²), ũ = u − b, from a solve-result JSON.
Eigen::Vector3d calibrated(const nlohmann::json& result, const Eigen::Vector3d& u);

// The poses of one device: the result's poses matched to the export document's windows (by
// mean) for their plan index and label. nominal_units_per_g <= 0: unknown.
PoseAnalysis analyse_poses(const nlohmann::json& result, const nlohmann::json& export_doc, const std::string& serial,
                           double nominal_units_per_g);

// Lambert azimuthal equal-area projection of a unit vector onto the unit disc of its
// hemisphere (upper: z >= 0, viewed from +z; lower: viewed from −z, mirrored so that the two
// discs read like a globe's two halves). Equal areas on the sphere are equal areas on the disc.
struct DiscPoint {
  double x = 0.0;
  double y = 0.0;
  bool upper = true;
};
DiscPoint equal_area(const Eigen::Vector3d& unit);

// One parameter over the device's sessions (oldest first).
struct DriftSeries {
  std::string name;  // "K00", "b1", ...
  std::vector<std::string> sessions;
  std::vector<double> created_s;
  std::vector<double> values;
  std::vector<double> stds;
};

// From a DeviceHistory reply: every non-structural-zero K entry and b, over the sessions that
// have a result (accepted or not) with the same model as `model` ("" = any).
std::vector<DriftSeries> drift_series(const nlohmann::json& history, const std::string& model);

}  // namespace calib::calibctl::report
