// SPDX-License-Identifier: MIT
// Truth generation, forward model and JSON form (see truth_model.hpp).
#include "truth_model.hpp"

#include <cmath>
#include <fstream>
#include <numbers>
#include <random>

namespace calib::mock {
namespace {

double uniform(std::mt19937_64& rng, double max_abs) {
  return std::uniform_real_distribution<double>(-max_abs, max_abs)(rng);
}

Eigen::Matrix3d random_rotation(std::mt19937_64& rng, double angle_deg) {
  std::normal_distribution<double> n(0.0, 1.0);
  Eigen::Vector3d axis(n(rng), n(rng), n(rng));
  axis.normalize();
  return Eigen::AngleAxisd(angle_deg * std::numbers::pi / 180.0, axis).toRotationMatrix();
}

nlohmann::json vec_json(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

nlohmann::json mat_json(const Eigen::Matrix3d& m) {
  nlohmann::json rows = nlohmann::json::array();
  for (int r = 0; r < 3; ++r) rows.push_back({m(r, 0), m(r, 1), m(r, 2)});
  return rows;
}

Result<Eigen::Vector3d> json_vec(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    return fail(ErrorCode::kInvalidArgument, std::string("truth: \"") + key + "\" must be 3 numbers");
  }
  Eigen::Vector3d v;
  for (int i = 0; i < 3; ++i) {
    if (!j[key][i].is_number()) return fail(ErrorCode::kInvalidArgument, std::string("truth: ") + key);
    v[i] = j[key][i].get<double>();
  }
  return v;
}

Result<Eigen::Matrix3d> json_mat(const nlohmann::json& j, const char* key) {
  if (!j.contains(key) || !j[key].is_array() || j[key].size() != 3) {
    return fail(ErrorCode::kInvalidArgument, std::string("truth: \"") + key + "\" must be 3x3");
  }
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    const auto& row = j[key][r];
    if (!row.is_array() || row.size() != 3) return fail(ErrorCode::kInvalidArgument, std::string("truth: ") + key);
    for (int c = 0; c < 3; ++c) {
      if (!row[c].is_number()) return fail(ErrorCode::kInvalidArgument, std::string("truth: ") + key);
      m(r, c) = row[c].get<double>();
    }
  }
  return m;
}

}  // namespace

TruthParams generate_truth(std::uint64_t seed, const TruthOptions& o, std::string serial) {
  std::mt19937_64 rng(seed);
  TruthParams t;
  t.serial = std::move(serial);
  t.g_mps2 = o.g_mps2;
  const double deg = std::numbers::pi / 180.0;
  Eigen::Matrix3d scale = Eigen::Matrix3d::Zero();
  for (int i = 0; i < 3; ++i) {
    scale(i, i) = o.g_mps2 / (o.counts_per_g * (1.0 + uniform(rng, o.max_scale_error)));
  }
  Eigen::Matrix3d mis = Eigen::Matrix3d::Identity();  // x = sensor x, y in the x-y plane
  mis(1, 0) = uniform(rng, o.max_misalignment_deg * deg);
  mis(2, 0) = uniform(rng, o.max_misalignment_deg * deg);
  mis(2, 1) = uniform(rng, o.max_misalignment_deg * deg);
  t.matrix = mis * scale;
  if (o.housing_rotation_deg > 0.0) {
    t.rotation = random_rotation(rng, o.housing_rotation_deg);
    t.matrix = *t.rotation * t.matrix;
  }
  for (int i = 0; i < 3; ++i) t.bias[i] = uniform(rng, o.max_offset_g) * o.counts_per_g;
  if (o.quadratic) {
    Eigen::Vector3d q;
    for (int i = 0; i < 3; ++i) q[i] = uniform(rng, o.max_quadratic_per_count);
    t.quadratic = q;
  }
  if (o.temperature) {
    Eigen::Vector3d btc;
    Eigen::Vector3d stc;
    for (int i = 0; i < 3; ++i) btc[i] = uniform(rng, o.max_bias_tc_mg_per_c * 1e-3) * o.counts_per_g;
    for (int i = 0; i < 3; ++i) stc[i] = uniform(rng, o.max_scale_tc_ppm_per_c * 1e-6);
    t.bias_tc = btc;
    t.scale_tc = stc;
  }
  if (o.mounting_rotation_deg > 0.0) t.mounting = random_rotation(rng, o.mounting_rotation_deg);
  return t;
}

Eigen::Vector3d expected_counts(const TruthParams& t, const Eigen::Vector3d& a_mps2, double temp_c) {
  return expected_counts(t, t.matrix.inverse(), a_mps2, temp_c);
}

Eigen::Vector3d expected_counts(const TruthParams& t, const Eigen::Matrix3d& matrix_inverse,
                                const Eigen::Vector3d& a_mps2, double temp_c) {
  const double dt = temp_c - t.ref_temp_c;
  Eigen::Vector3d v = matrix_inverse * a_mps2;  // v = diag(1 + s_tc·ΔT)·(ũ + q∘ũ²)
  if (t.scale_tc) {
    for (int i = 0; i < 3; ++i) v[i] /= 1.0 + (*t.scale_tc)[i] * dt;
  }
  Eigen::Vector3d u_tilde = v;
  if (t.quadratic) {
    for (int i = 0; i < 3; ++i) {
      const double q = (*t.quadratic)[i];
      // q·ũ² + ũ − v = 0, root nearest v, in the cancellation-free form.
      const double disc = 1.0 + 4.0 * q * v[i];
      u_tilde[i] = disc > 0.0 ? 2.0 * v[i] / (1.0 + std::sqrt(disc)) : v[i];
    }
  }
  Eigen::Vector3d b = t.bias;
  if (t.bias_tc) b += *t.bias_tc * dt;
  return u_tilde + b;
}

nlohmann::json truth_to_json(const TruthParams& t, bool include_mounting) {
  nlohmann::json j;
  j["matrix"] = mat_json(t.matrix);
  j["bias"] = vec_json(t.bias);
  j["noise_counts"] = vec_json(t.noise_counts);
  j["g"] = t.g_mps2;
  j["serial"] = t.serial;
  if (t.quadratic) j["quadratic"] = vec_json(*t.quadratic);
  if (t.bias_tc) j["bias_tc"] = vec_json(*t.bias_tc);
  if (t.scale_tc) j["scale_tc"] = vec_json(*t.scale_tc);
  if (t.bias_tc || t.scale_tc) j["ref_temp_c"] = t.ref_temp_c;
  if (t.rotation) j["rotation"] = mat_json(*t.rotation);
  if (include_mounting) j["mounting"] = mat_json(t.mounting);
  return j;
}

Result<TruthParams> truth_from_json(const nlohmann::json& j) {
  if (!j.is_object()) return fail(ErrorCode::kInvalidArgument, "truth: expected a JSON object");
  TruthParams t;
  auto m = json_mat(j, "matrix");
  if (!m) return std::unexpected(m.error());
  t.matrix = *m;
  if (std::abs(t.matrix.determinant()) < 1e-15) return fail(ErrorCode::kInvalidArgument, "truth: singular matrix");
  auto b = json_vec(j, "bias");
  if (!b) return std::unexpected(b.error());
  t.bias = *b;
  if (j.contains("noise_counts")) {
    auto n = json_vec(j, "noise_counts");
    if (!n) return std::unexpected(n.error());
    t.noise_counts = *n;
  }
  if (j.contains("g") && j["g"].is_number()) t.g_mps2 = j["g"].get<double>();
  if (j.contains("serial") && j["serial"].is_string()) t.serial = j["serial"].get<std::string>();
  for (const char* key : {"quadratic", "bias_tc", "scale_tc"}) {
    if (!j.contains(key)) continue;
    auto v = json_vec(j, key);
    if (!v) return std::unexpected(v.error());
    (std::string(key) == "quadratic" ? t.quadratic : std::string(key) == "bias_tc" ? t.bias_tc : t.scale_tc) = *v;
  }
  if (j.contains("ref_temp_c") && j["ref_temp_c"].is_number()) t.ref_temp_c = j["ref_temp_c"].get<double>();
  if (j.contains("rotation")) {
    auto r = json_mat(j, "rotation");
    if (!r) return std::unexpected(r.error());
    t.rotation = *r;
  }
  if (j.contains("mounting")) {
    auto r = json_mat(j, "mounting");
    if (!r) return std::unexpected(r.error());
    t.mounting = *r;
  }
  return t;
}

Result<std::vector<TruthParams>> read_truth_file(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) return fail(ErrorCode::kNotFound, "cannot open truth file " + path.string());
  const nlohmann::json j = nlohmann::json::parse(in, nullptr, false);
  if (j.is_discarded()) return fail(ErrorCode::kInvalidArgument, path.string() + ": not valid JSON");
  std::vector<TruthParams> out;
  if (j.is_array()) {
    for (const auto& e : j) {
      auto t = truth_from_json(e);
      if (!t) return std::unexpected(t.error());
      out.push_back(*t);
    }
  } else {
    auto t = truth_from_json(j);
    if (!t) return std::unexpected(t.error());
    out.push_back(*t);
  }
  if (out.empty()) return fail(ErrorCode::kInvalidArgument, path.string() + ": empty truth array");
  return out;
}

}  // namespace calib::mock
