// SPDX-License-Identifier: MIT
// CalibrationResult → Calibration, CalibrationState → io.calibd Calibration JSON.
#include "calib/flash/calibration_value.hpp"

#include <cmath>

namespace calib::flash {
namespace {

bool fits_float(double v) {
  return std::isfinite(v) && std::abs(v) < 3.0e38;
}

nlohmann::json vec3(const std::array<double, 3>& v) {
  return nlohmann::json::array({v[0], v[1], v[2]});
}

bool three_numbers(const nlohmann::json& a, std::array<double, 3>& out) {
  if (!a.is_array() || a.size() != 3) return false;
  for (std::size_t i = 0; i < 3; ++i) {
    if (!a[i].is_number()) return false;
    out[i] = a[i].get<double>();
  }
  return true;
}

// j[key] as three numbers; absent or null leaves `out` at zero when `optional`.
bool read_vec3(const nlohmann::json& j, const char* key, bool optional, std::array<double, 3>& out) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return optional;
  return three_numbers(*it, out);
}

}  // namespace

Result<drivers::Calibration> calibration_from_result(const solver::CalibrationResult& r, std::uint64_t unix_s) {
  drivers::Calibration c;
  c.model = std::string(solver::model_name(r.model)) + (r.has_temperature ? "+t" : "");
  bool ok = fits_float(r.g_mps2);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) c.matrix[static_cast<std::size_t>(i * 3 + j)] = r.matrix(i, j);
    const auto k = static_cast<std::size_t>(i);
    c.bias[k] = r.bias[i];
    c.quadratic[k] = r.has_quadratic ? r.quadratic[i] : 0.0;
    c.bias_tc[k] = r.has_temperature ? r.bias_tc[i] : 0.0;
    c.scale_tc[k] = r.has_temperature ? r.scale_tc[i] : 0.0;
    ok = ok && fits_float(c.bias[k]) && fits_float(c.quadratic[k]) && fits_float(c.bias_tc[k]) &&
         fits_float(c.scale_tc[k]);
  }
  for (double v : c.matrix) ok = ok && fits_float(v);
  c.ref_temp_c = r.has_temperature ? r.ref_temp_c : 0.0;
  ok = ok && fits_float(c.ref_temp_c);
  if (!ok) return fail(ErrorCode::kInvalidArgument, "calibration has non-finite or out-of-range parameters");
  c.g_mps2 = r.g_mps2;
  c.calibrated_unix_s = unix_s;
  return c;
}

nlohmann::json calibration_json(const drivers::CalibrationState& st) {
  if (!st.has_calibration) return nullptr;
  const auto& v = st.value;
  const std::string base = v.model.substr(0, v.model.find('+'));
  const bool quadratic = base.ends_with('q');
  const bool temperature = v.model.ends_with("+t");
  nlohmann::json m = nlohmann::json::array();
  for (std::size_t i = 0; i < 3; ++i) m.push_back({v.matrix[i * 3], v.matrix[i * 3 + 1], v.matrix[i * 3 + 2]});
  nlohmann::json j = {{"generation", st.generation}, {"model", base}, {"matrix", m}, {"bias", vec3(v.bias)}};
  j["quadratic"] = quadratic ? vec3(v.quadratic) : nlohmann::json(nullptr);
  j["ref_temp_c"] = temperature ? nlohmann::json(v.ref_temp_c) : nlohmann::json(nullptr);
  j["bias_tc"] = temperature ? vec3(v.bias_tc) : nlohmann::json(nullptr);
  j["scale_tc"] = temperature ? vec3(v.scale_tc) : nlohmann::json(nullptr);
  j["g_mps2"] = v.g_mps2;
  j["calibrated_unix_s"] = v.calibrated_unix_s;
  return j;
}

Result<drivers::CalibrationState> calibration_state_from_json(const nlohmann::json& j) {
  drivers::CalibrationState st;
  if (j.is_null()) return st;
  const auto bad = [](const char* what) {
    return fail(ErrorCode::kCorrupt, std::string("calibration object: missing or unreadable ") + what);
  };
  if (!j.is_object()) return bad("object");
  if (!j.value("model", nlohmann::json()).is_string()) return bad("model");
  if (!j.value("generation", nlohmann::json()).is_number_unsigned()) return bad("generation");
  const auto& m = j.value("matrix", nlohmann::json());
  if (!m.is_array() || m.size() != 3) return bad("matrix");
  auto& v = st.value;
  for (std::size_t i = 0; i < 3; ++i) {
    std::array<double, 3> row{};
    if (!three_numbers(m[i], row)) return bad("matrix");
    for (std::size_t k = 0; k < 3; ++k) v.matrix[i * 3 + k] = row[k];
  }
  if (!read_vec3(j, "bias", false, v.bias)) return bad("bias");
  if (!read_vec3(j, "quadratic", true, v.quadratic)) return bad("quadratic");
  if (!read_vec3(j, "bias_tc", true, v.bias_tc)) return bad("bias_tc");
  if (!read_vec3(j, "scale_tc", true, v.scale_tc)) return bad("scale_tc");
  if (!j.value("g_mps2", nlohmann::json()).is_number()) return bad("g_mps2");
  const auto& ref = j.value("ref_temp_c", nlohmann::json());
  if (!ref.is_null() && !ref.is_number()) return bad("ref_temp_c");
  const auto& when = j.value("calibrated_unix_s", nlohmann::json());
  if (!when.is_null() && !when.is_number_unsigned()) return bad("calibrated_unix_s");
  st.has_calibration = true;
  st.generation = j["generation"].get<std::uint32_t>();
  v.model = j["model"].get<std::string>() + (ref.is_null() ? "" : "+t");
  v.ref_temp_c = ref.is_null() ? 0.0 : ref.get<double>();
  v.g_mps2 = j["g_mps2"].get<double>();
  v.calibrated_unix_s = when.is_null() ? 0 : when.get<std::uint64_t>();
  return st;
}

}  // namespace calib::flash
