// SPDX-License-Identifier: MIT
// The true (hidden) calibration of a simulated accelerometer, and the forward model from
// specific force to expected raw output. Canonical form (DESIGN.md §3):
//   ũ = u − b(T),  b(T) = b + b_tc·(T − T0)                          counts
//   a = K · diag(1 + s_tc·(T − T0)) · (ũ + q∘ũ²)                     m/s²
// K = R_housing · T_mis · S, S = diag(g / (c·(1 + e_i))) with scale errors e_i, T_mis
// lower-triangular small-angle misalignment. The forward model inverts this per axis.
#pragma once

#include <Eigen/Dense>
#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calib/result.hpp"

namespace calib::mock {

inline constexpr double kStandardGravity = 9.80665;

struct TruthParams {
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();    // K, m/s² per count
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();          // counts
  Eigen::Vector3d noise_counts = Eigen::Vector3d::Zero();  // per-sample σ, counts
  double g_mps2 = kStandardGravity;
  std::string serial;
  std::optional<Eigen::Vector3d> quadratic;  // 1/count
  std::optional<Eigen::Vector3d> bias_tc;    // counts/°C
  std::optional<Eigen::Vector3d> scale_tc;   // 1/°C
  double ref_temp_c = 25.0;
  std::optional<Eigen::Matrix3d> rotation;                 // housing rotation included in K
  Eigen::Matrix3d mounting = Eigen::Matrix3d::Identity();  // device→fixture (fixture mode)
};

// What to draw when generating a truth from a seed.
struct TruthOptions {
  double counts_per_g = 2048.0;
  double max_scale_error = 0.05;      // ±5 %
  double max_misalignment_deg = 1.0;  // ±1°
  double housing_rotation_deg = 0.0;  // 0: none
  double max_offset_g = 0.080;        // ±80 mg
  bool quadratic = false;
  double max_quadratic_per_count = 2e-7;
  bool temperature = false;
  double max_bias_tc_mg_per_c = 0.5;
  double max_scale_tc_ppm_per_c = 100.0;
  double g_mps2 = kStandardGravity;
  double mounting_rotation_deg = 0.0;  // fixture mode: random mounting of this size
};

TruthParams generate_truth(std::uint64_t seed, const TruthOptions& options, std::string serial);

// Expected (noise-free, unquantised) raw output for specific force a (device frame).
Eigen::Vector3d expected_counts(const TruthParams& truth, const Eigen::Vector3d& a_mps2, double temp_c);
// Same, with K⁻¹ precomputed (the per-sample path of the sensor).
Eigen::Vector3d expected_counts(const TruthParams& truth, const Eigen::Matrix3d& matrix_inverse,
                                const Eigen::Vector3d& a_mps2, double temp_c);

nlohmann::json truth_to_json(const TruthParams& truth, bool include_mounting);
Result<TruthParams> truth_from_json(const nlohmann::json& j);
Result<std::vector<TruthParams>> read_truth_file(const std::filesystem::path& path);

}  // namespace calib::mock
