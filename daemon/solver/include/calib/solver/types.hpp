// SPDX-License-Identifier: MIT
// Inputs and outputs of the calibration solver (daemon/solver, library calib_core).
//
// Canonical form of every model:  a = K · (ũ + q∘ũ²),  ũ = u − b(T)
//   u raw output (input units: counts, g or m/s²), a specific force in m/s², sensor frame.
//   +t terms: b(T) = b + bias_tc·(T − T0),  K(T) = K · diag(1 + scale_tc·(T − T0)).
// The solver does no I/O: callers hand it pose windows and get a result value back.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/result.hpp"

namespace calib::solver {

enum class Model { kM6, kM9, kM12, kM9q, kM12q };
enum class Method { kSixPosition, kKnown, kEllipsoid, kAutocal, kMle };

// One still interval: statistics of the raw samples collected in one orientation.
struct PoseWindow {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();  // input units
  Eigen::Matrix3d cov = Eigen::Matrix3d::Zero();   // per-sample covariance, input units²
  int n = 0;                                       // samples averaged into `mean`
  double temp_c = 0.0;                             // mean temperature (NaN when unknown)
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  // Gravity direction in the sensor frame (unit vector, "up" = where +a points when
  // still), when the orientation is known from a plan or a fixture.
  std::optional<Eigen::Vector3d> gravity_dir;
};

// Default verdict tolerance: predicted worst-direction 1σ error of the calibrated output, mg.
// Consumer MEMS parts (BMI160, MPU-6050, FXOS8700 class) keep 0.5–2 mg of per-pose systematic
// error after calibration; 5 mg accepts those and rejects a calibration off by more than ~0.5 %
// in scale or ~0.3° in alignment somewhere on the sphere.
inline constexpr double kDefaultToleranceMg = 5.0;
// 1 mg in m/s² (standard gravity).
inline constexpr double kMgMps2 = 9.80665e-3;

struct SolveOptions {
  Model model = Model::kM9;
  Method method = Method::kAutocal;
  bool temperature_terms = false;  // +t extension
  double g_mps2 = 9.80665;
  bool robust = false;  // Cauchy loss; flags outlier poses instead of failing
  // Sensor description used for plausibility checks (0 = unknown, skip that check).
  double nominal_units_per_g = 0.0;  // e.g. 16384 counts/g, 1 for g, 9.80665 for m/s²
  double range_units = 0.0;          // full-scale in input units (saturation check)

  // Additions (solver engineer). All optional; defaults give the documented behaviour.
  std::string g_source = "default";                              // how g_mps2 was chosen: "default", "given", "wgs84"
  double nominal_offset_units = 0.0;                             // raw zero used for rms_norm_error_before (e.g. 32768)
  double ref_temp_c = std::numeric_limits<double>::quiet_NaN();  // T0 of +t; NaN = mean pose temperature
  bool compute_lopo = true;                                      // leave-one-pose-out refits (cost: one refit per pose)
  // Acceptance: residual RMS threshold = residual_k · predicted RMS + residual_allowance_mps2.
  double residual_k = 3.0;
  double residual_allowance_mps2 = 1.0e-3;
  double max_condition = 1.0e6;           // of the column-normalised weighted Jacobian
  double scale_tolerance = 0.2;           // |scale / nominal − 1| allowed
  double max_offset_fraction = 0.25;      // |b − nominal offset| allowed, as a fraction of range
  double canonical_max_angle_deg = 20.0;  // known orientation from nearest canonical axis
  // Size of one quantisation step in input units (counts: 1). Used as the floor 1/12 step² of
  // a pose covariance that is singular (e.g. a quiet axis); 0 = unknown, a tiny relative floor.
  double quantum_units = 0.0;
  // Per-pose error floor σ_p (docs/solver.md, "Error floor"): estimated by REML jointly with the
  // parameters, poses weighted by 1/(σ²/n + σ_p²). false = white noise only (count weights).
  bool estimate_floor = true;
  // Verdict: reject when the predicted worst-direction 1σ error of the calibrated output
  // (parameter covariance incl. σ_p, plus σ_p) exceeds this, mg. Session parameter `tolerance_mg`.
  double tolerance_mg = kDefaultToleranceMg;
  // When the residuals exceed the white noise, refit the richer models (m9 → m9q, m6 → m9, m12 →
  // m12q, +t with temperatures) and name the one with the lowest leave-one-pose-out error.
  bool advise_models = true;
};

// A machine-readable reason attached to a verdict, e.g. {"residual_rms_high", "..."}.
struct Reason {
  std::string code;
  std::string detail;
};

struct PoseResidual {
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  int n = 0;
  double residual_mps2 = 0.0;  // ‖a‖ − g for this pose after calibration
  bool outlier = false;        // flagged by the robust loss
  // Externally studentised residual (√ of χ²_k statistic with the robust floor, error_floor.hpp);
  // NaN for poses the fit did not use.
  double z = std::numeric_limits<double>::quiet_NaN();
};

struct CalibrationResult {
  Model model = Model::kM9;
  Method method = Method::kAutocal;
  double g_mps2 = 9.80665;
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();  // K
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();        // b
  Eigen::Vector3d quadratic = Eigen::Vector3d::Zero();   // q (quadratic models)
  Eigen::Vector3d bias_tc = Eigen::Vector3d::Zero();     // +t
  Eigen::Vector3d scale_tc = Eigen::Vector3d::Zero();    // +t
  double ref_temp_c = 0.0;
  bool has_quadratic = false;
  bool has_temperature = false;

  Eigen::Matrix3d matrix_std = Eigen::Matrix3d::Zero();  // 1σ
  Eigen::Vector3d bias_std = Eigen::Vector3d::Zero();
  Eigen::Matrix3d matrix_crlb = Eigen::Matrix3d::Zero();  // Cramér–Rao 1σ bound
  Eigen::Vector3d bias_crlb = Eigen::Vector3d::Zero();
  Eigen::Vector3d quadratic_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_tc_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale_tc_std = Eigen::Vector3d::Zero();
  Eigen::Vector3d quadratic_crlb = Eigen::Vector3d::Zero();
  Eigen::Vector3d bias_tc_crlb = Eigen::Vector3d::Zero();
  Eigen::Vector3d scale_tc_crlb = Eigen::Vector3d::Zero();
  Eigen::MatrixXd covariance;                // full, in parameter order below
  std::vector<std::string> parameter_names;  // e.g. "K00", "b0", "q1"

  // Readable form (every model): rows of K⁻¹ are the sensor's sensitive axes.
  Eigen::Vector3d scale_factors = Eigen::Vector3d::Zero();         // m/s² per input unit: 1/‖row‖
  Eigen::Vector3d misalignment_deg = Eigen::Vector3d::Zero();      // non-orthogonality xy, xz, yz
  Eigen::Vector3d scale_factors_std = Eigen::Vector3d::Zero();     // 1σ of scale_factors
  Eigen::Vector3d misalignment_deg_std = Eigen::Vector3d::Zero();  // 1σ of misalignment_deg

  std::vector<PoseResidual> poses;
  double rms_norm_error_before = 0.0;  // m/s², nominal scale
  double rms_norm_error_after = 0.0;   // m/s²
  double lopo_rms_mps2 = 0.0;          // leave-one-pose-out prediction error
  double condition_number = 0.0;       // of the design (Jacobian)
  double solve_time_s = 0.0;
  int iterations = 0;

  bool accepted = false;
  std::vector<Reason> reasons;

  // Additions (solver engineer).
  std::string g_source = "default";
  double predicted_rms_mps2 = 0.0;       // RMS(‖a‖ − g) the pose-mean noise alone explains
  double residual_threshold_mps2 = 0.0;  // acceptance threshold actually applied
  double chi2_scale = 1.0;               // factor applied to the covariance (≥ 1)
  int redundancy = 0;                    // equations − parameters
  bool orientations_known = false;       // directions used as known (known, six-position)
  std::vector<Reason> warnings;          // do not reject, but worth reading
  double error_floor_mg = 0.0;           // σ_p, per axis of a, mg (REML; 0 when white noise explains all)
  bool error_floor_significant = false;  // the residuals fail the white-noise χ² test at 1 %
  double predicted_error_mg = 0.0;       // worst-direction 1σ of the calibrated output at 1 g, mg
  // The direction of the specific force (unit vector, sensor frame) where that error is largest.
  Eigen::Vector3d predicted_error_direction = Eigen::Vector3d::Zero();
  double tolerance_mg = kDefaultToleranceMg;  // the verdict's limit for predicted_error_mg
  std::string suggested_model;                // richer model that lowers the LOPO error (empty: none)
  double outlier_z_bound = 0.0;               // z above which a pose is an outlier (pose_outlier)
  bool converged = true;                      // the iterative fit converged (not_converged otherwise)
};

std::string_view model_name(Model m) noexcept;     // "m6", "m9", "m12", "m9q", "m12q"
std::string_view method_name(Method m) noexcept;   // "six-position", "known", ...
Result<Model> parse_model(std::string_view name);  // accepts "m9", "m9+t" sets nothing: see solve()
Result<Method> parse_method(std::string_view name);

}  // namespace calib::solver
