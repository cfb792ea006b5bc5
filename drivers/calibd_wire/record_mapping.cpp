// SPDX-License-Identifier: MIT
// Calibration <-> cal_record for the calibd-wire family (see record_mapping.hpp).
#include "calibd_wire/record_mapping.hpp"

#include <array>
#include <cmath>
#include <optional>
#include <string_view>

namespace calib::drivers::wire {
namespace {

struct ModelName {
  std::uint16_t id = CAL_MODEL_NONE;
  std::uint16_t flags = 0;
};

constexpr std::array<std::pair<std::string_view, std::uint16_t>, 5> kModels = {{{"m6", CAL_MODEL_M6},
                                                                                {"m9", CAL_MODEL_M9},
                                                                                {"m12", CAL_MODEL_M12},
                                                                                {"m9q", CAL_MODEL_M9Q},
                                                                                {"m12q", CAL_MODEL_M12Q}}};

std::optional<ModelName> parse_model(std::string_view name) {
  ModelName m;
  if (name.ends_with("+t")) {
    m.flags |= CAL_FLAG_TEMPERATURE;
    name.remove_suffix(2);
  }
  for (const auto& [text, id] : kModels) {
    if (text != name) continue;
    m.id = id;
    if (id == CAL_MODEL_M9Q || id == CAL_MODEL_M12Q) m.flags |= CAL_FLAG_QUADRATIC;
    return m;
  }
  return std::nullopt;
}

std::string model_name(std::uint16_t id, std::uint16_t flags) {
  std::string out = "none";
  for (const auto& [text, model] : kModels) {
    if (model == id) out = std::string(text);
  }
  if ((flags & CAL_FLAG_TEMPERATURE) != 0) out += "+t";
  return out;
}

bool fits_float(double v) {
  return std::isfinite(v) && std::abs(v) < 3.0e38;
}

template <std::size_t N>
bool any_nonzero(const std::array<double, N>& a) {
  for (double v : a) {
    if (v != 0.0) return true;
  }
  return false;
}

double as_float(double v) {
  return static_cast<double>(static_cast<float>(v));
}

template <std::size_t N>
std::array<double, N> as_float(const std::array<double, N>& a) {
  std::array<double, N> out{};
  for (std::size_t i = 0; i < N; ++i) out[i] = as_float(a[i]);
  return out;
}

}  // namespace

Result<cal_record> record_from_calibration(const Calibration& value, std::uint32_t generation) {
  const auto model = parse_model(value.model);
  if (!model) return fail(ErrorCode::kInvalidArgument, "calibd-wire cannot store model '" + value.model + "'");
  cal_record rec{};
  rec.generation = generation;
  rec.model_id = model->id;
  rec.flags = model->flags;
  const bool quad = (rec.flags & CAL_FLAG_QUADRATIC) != 0;
  const bool temp = (rec.flags & CAL_FLAG_TEMPERATURE) != 0;
  std::string bad;
  auto put = [&](double v, float& out, const std::string& field) {
    if (!fits_float(v)) {
      if (bad.empty()) bad = field;
      return;
    }
    out = static_cast<float>(v);
  };
  for (std::size_t i = 0; i < 9; ++i) put(value.matrix[i], rec.matrix[i], "matrix[" + std::to_string(i) + "]");
  for (std::size_t i = 0; i < 3; ++i) {
    const std::string n = "[" + std::to_string(i) + "]";
    put(value.bias[i], rec.bias[i], "bias" + n);
    put(quad ? value.quadratic[i] : 0.0, rec.quadratic[i], "quadratic" + n);
    put(temp ? value.bias_tc[i] : 0.0, rec.bias_tc[i], "bias_tc" + n);
    put(temp ? value.scale_tc[i] : 0.0, rec.scale_tc[i], "scale_tc" + n);
  }
  put(value.ref_temp_c, rec.ref_temp_c, "ref_temp_c");
  put(value.g_mps2, rec.g_mps2, "g_mps2");
  if (!bad.empty()) return fail(ErrorCode::kInvalidArgument, "calibration " + bad + " does not fit a float32");
  rec.calibrated_unix_s = value.calibrated_unix_s;
  return rec;
}

Calibration calibration_from_record(const cal_record& record) {
  Calibration c;
  c.model = model_name(record.model_id, record.flags);
  for (std::size_t i = 0; i < 9; ++i) c.matrix[i] = record.matrix[i];
  for (std::size_t i = 0; i < 3; ++i) {
    c.bias[i] = record.bias[i];
    c.quadratic[i] = record.quadratic[i];
    c.bias_tc[i] = record.bias_tc[i];
    c.scale_tc[i] = record.scale_tc[i];
  }
  c.ref_temp_c = record.ref_temp_c;
  c.g_mps2 = record.g_mps2;
  c.calibrated_unix_s = record.calibrated_unix_s;
  return c;
}

CalibrationState state_from_cal_info(const proto::CalInfo& info) {
  CalibrationState s;
  s.has_calibration = info.has_record;
  s.generation = info.has_record ? info.generation : 0;
  if (info.has_record) {
    s.value = calibration_from_record(info.record);
    s.location = "flash slot " + std::to_string(info.active_slot);
  }
  return s;
}

StoragePlan plan_record_storage(const Calibration& wanted) {
  StoragePlan plan;
  const auto model = parse_model(wanted.model);
  if (!model) {
    plan.host_side = "everything (model '" + wanted.model + "' has no calibd-wire record)";
    return plan;
  }
  const bool quad = (model->flags & CAL_FLAG_QUADRATIC) != 0;
  const bool temp = (model->flags & CAL_FLAG_TEMPERATURE) != 0;
  Calibration on = wanted;
  on.matrix = as_float(wanted.matrix);
  on.bias = as_float(wanted.bias);
  on.quadratic = quad ? as_float(wanted.quadratic) : std::array<double, 3>{};
  on.bias_tc = temp ? as_float(wanted.bias_tc) : std::array<double, 3>{};
  on.scale_tc = temp ? as_float(wanted.scale_tc) : std::array<double, 3>{};
  on.ref_temp_c = as_float(wanted.ref_temp_c);
  on.g_mps2 = as_float(wanted.g_mps2);
  std::string rest;
  auto note = [&](bool dropped, const char* what) {
    if (!dropped) return;
    rest += rest.empty() ? "" : ", ";
    rest += what;
  };
  note(!quad && any_nonzero(wanted.quadratic), "quadratic terms");
  note(!temp && (any_nonzero(wanted.bias_tc) || any_nonzero(wanted.scale_tc)), "temperature terms");
  plan.on_device = on;
  plan.complete = rest.empty();
  plan.host_side = rest;
  return plan;
}

}  // namespace calib::drivers::wire
