// Inputs and outputs of the calibration solver (daemon/solver, library calib_core).
//
// Canonical form of every model:  a = K · (ũ + q∘ũ²),  ũ = u − b(T)
//   u raw output (input units: counts, g or m/s²), a specific force in m/s², sensor frame.
//   +t terms: b(T) = b + bias_tc·(T − T0),  K(T) = K · diag(1 + scale_tc·(T − T0)).
// The solver does no I/O: callers hand it pose windows and get a result value back.
#pragma once

#include <Eigen/Core>
#include <optional>
#include <string>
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

struct SolveOptions {
  Model model = Model::kM9;
  Method method = Method::kAutocal;
  bool temperature_terms = false;  // +t extension
  double g_mps2 = 9.80665;
  bool robust = false;             // Cauchy loss; flags outlier poses instead of failing
  // Sensor description used for plausibility checks (0 = unknown, skip that check).
  double nominal_units_per_g = 0.0;  // e.g. 16384 counts/g, 1 for g, 9.80665 for m/s²
  double range_units = 0.0;          // full-scale in input units (saturation check)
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
  Eigen::Matrix3d matrix_crlb = Eigen::Matrix3d::Zero(); // Cramér–Rao 1σ bound
  Eigen::Vector3d bias_crlb = Eigen::Vector3d::Zero();
  Eigen::MatrixXd covariance;                            // full, in parameter order below
  std::vector<std::string> parameter_names;              // e.g. "K00", "b0", "q1"

  // m9 / m6 readable form: K = T·S with T unit lower-triangular-ish misalignment.
  Eigen::Vector3d scale_factors = Eigen::Vector3d::Zero();       // m/s² per input unit
  Eigen::Vector3d misalignment_deg = Eigen::Vector3d::Zero();    // three angles

  std::vector<PoseResidual> poses;
  double rms_norm_error_before = 0.0;  // m/s², nominal scale
  double rms_norm_error_after = 0.0;   // m/s²
  double lopo_rms_mps2 = 0.0;          // leave-one-pose-out prediction error
  double condition_number = 0.0;       // of the design (Jacobian)
  double solve_time_s = 0.0;
  int iterations = 0;

  bool accepted = false;
  std::vector<Reason> reasons;
};

std::string_view model_name(Model m) noexcept;    // "m6", "m9", "m12", "m9q", "m12q"
std::string_view method_name(Method m) noexcept;  // "six-position", "known", ...
Result<Model> parse_model(std::string_view name);   // accepts "m9", "m9+t" sets nothing: see solve()
Result<Method> parse_method(std::string_view name);

}  // namespace calib::solver
