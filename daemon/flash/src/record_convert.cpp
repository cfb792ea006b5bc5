// CalibrationResult ⇄ cal_record ⇄ io.calibd Calibration JSON.
#include "calib/flash/record_convert.hpp"

#include <cmath>

#include "calibd_wire/record_mapping.hpp"

namespace calib::flash {
namespace {

std::uint16_t model_id(solver::Model m) {
  switch (m) {
    case solver::Model::kM6: return CAL_MODEL_M6;
    case solver::Model::kM9: return CAL_MODEL_M9;
    case solver::Model::kM12: return CAL_MODEL_M12;
    case solver::Model::kM9q: return CAL_MODEL_M9Q;
    case solver::Model::kM12q: return CAL_MODEL_M12Q;
  }
  return CAL_MODEL_NONE;
}

const char* model_text(std::uint16_t id) {
  switch (id) {
    case CAL_MODEL_M6: return "m6";
    case CAL_MODEL_M9: return "m9";
    case CAL_MODEL_M12: return "m12";
    case CAL_MODEL_M9Q: return "m9q";
    case CAL_MODEL_M12Q: return "m12q";
    default: return "none";
  }
}

bool fits_float(double v) {
  return std::isfinite(v) && std::abs(v) < 3.0e38;
}

nlohmann::json vec3(const float* v) { return nlohmann::json::array({v[0], v[1], v[2]}); }

}  // namespace

Result<cal_record> record_from_result(const solver::CalibrationResult& r, std::uint32_t generation,
                                      std::uint64_t unix_s) {
  cal_record rec{};
  rec.generation = generation;
  rec.model_id = model_id(r.model);
  rec.flags = 0;
  if (r.has_quadratic) rec.flags |= CAL_FLAG_QUADRATIC;
  if (r.has_temperature) rec.flags |= CAL_FLAG_TEMPERATURE;
  const auto put = [](double v, float& out) {
    if (!fits_float(v)) return false;
    out = static_cast<float>(v);
    return true;
  };
  bool ok = true;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) ok = ok && put(r.matrix(i, j), rec.matrix[i * 3 + j]);
    ok = ok && put(r.bias[i], rec.bias[i]);
    ok = ok && put(r.has_quadratic ? r.quadratic[i] : 0.0, rec.quadratic[i]);
    ok = ok && put(r.has_temperature ? r.bias_tc[i] : 0.0, rec.bias_tc[i]);
    ok = ok && put(r.has_temperature ? r.scale_tc[i] : 0.0, rec.scale_tc[i]);
  }
  ok = ok && put(r.has_temperature ? r.ref_temp_c : 0.0, rec.ref_temp_c);
  ok = ok && put(r.g_mps2, rec.g_mps2);
  if (!ok) return fail(ErrorCode::kInvalidArgument, "calibration has non-finite or out-of-range parameters");
  if (rec.model_id == CAL_MODEL_NONE) return fail(ErrorCode::kInvalidArgument, "unknown model");
  rec.calibrated_unix_s = unix_s;
  return rec;
}

nlohmann::json calibration_json(const cal_record& rec) {
  nlohmann::json m = nlohmann::json::array();
  for (int i = 0; i < 3; ++i) {
    m.push_back({rec.matrix[i * 3], rec.matrix[i * 3 + 1], rec.matrix[i * 3 + 2]});
  }
  nlohmann::json j = {{"generation", rec.generation}, {"model", model_text(rec.model_id)},
                      {"matrix", m}, {"bias", vec3(rec.bias)}};
  j["quadratic"] = (rec.flags & CAL_FLAG_QUADRATIC) ? vec3(rec.quadratic) : nlohmann::json(nullptr);
  const bool temp = (rec.flags & CAL_FLAG_TEMPERATURE) != 0;
  j["ref_temp_c"] = temp ? nlohmann::json(rec.ref_temp_c) : nlohmann::json(nullptr);
  j["bias_tc"] = temp ? vec3(rec.bias_tc) : nlohmann::json(nullptr);
  j["scale_tc"] = temp ? vec3(rec.scale_tc) : nlohmann::json(nullptr);
  j["g_mps2"] = rec.g_mps2;
  j["calibrated_unix_s"] = rec.calibrated_unix_s;
  return j;
}

nlohmann::json calibration_json(const drivers::CalibrationState& state) {
  if (!state.has_calibration) return nullptr;
  auto rec = drivers::wire::record_from_calibration(state.value, state.generation);
  if (!rec) return nullptr;
  return calibration_json(*rec);
}

}  // namespace calib::flash
