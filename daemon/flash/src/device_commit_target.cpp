// SPDX-License-Identifier: MIT
// CommitTarget over drivers::Device (see device_commit_target.hpp).
#include "calib/flash/device_commit_target.hpp"

#include <array>
#include <string_view>
#include <utility>

namespace calib::flash {
namespace {

struct ModelId {
  std::string_view name;
  std::uint16_t id;
};
constexpr std::array<ModelId, 5> kModels = {{{"m6", CAL_MODEL_M6},
                                             {"m9", CAL_MODEL_M9},
                                             {"m12", CAL_MODEL_M12},
                                             {"m9q", CAL_MODEL_M9Q},
                                             {"m12q", CAL_MODEL_M12Q}}};

// The driver's messages name the step inside ("write calibration: stage: NAK …",
// "… staged read-back differs in …"); the flow wants it first.
std::string step_of(std::string_view message) {
  constexpr std::array<std::pair<std::string_view, std::string_view>, 8> kMarks = {{
      {"read active", "read"},
      {"stage:", "stage"},
      {"read back staged", "readback"},
      {"staged read-back", "readback"},
      {"commit:", "commit"},
      {"committed record", "commit"},
      {"confirm:", "confirm"},
      {"reloaded from flash", "confirm"},
  }};
  for (const auto& [mark, step] : kMarks) {
    if (message.find(mark) != std::string_view::npos) return std::string(step);
  }
  return "stage";  // validation before the first request: nothing was sent
}

}  // namespace

Result<cal_record> record_of(const drivers::Calibration& value, std::uint32_t generation) {
  const std::string_view model = std::string_view(value.model).substr(0, value.model.find('+'));
  const bool temperature = value.model.ends_with("+t");
  cal_record rec{};
  rec.model_id = CAL_MODEL_NONE;
  for (const auto& m : kModels) {
    if (m.name == model) rec.model_id = m.id;
  }
  if (rec.model_id == CAL_MODEL_NONE) return fail(ErrorCode::kInvalidArgument, "unknown model " + value.model);
  const bool quadratic = model.ends_with('q');
  rec.generation = generation;
  rec.flags = static_cast<std::uint16_t>((quadratic ? CAL_FLAG_QUADRATIC : 0) | (temperature ? CAL_FLAG_TEMPERATURE : 0));
  for (std::size_t i = 0; i < 9; ++i) rec.matrix[i] = static_cast<float>(value.matrix[i]);
  for (std::size_t i = 0; i < 3; ++i) {
    rec.bias[i] = static_cast<float>(value.bias[i]);
    rec.quadratic[i] = quadratic ? static_cast<float>(value.quadratic[i]) : 0.0F;
    rec.bias_tc[i] = temperature ? static_cast<float>(value.bias_tc[i]) : 0.0F;
    rec.scale_tc[i] = temperature ? static_cast<float>(value.scale_tc[i]) : 0.0F;
  }
  rec.ref_temp_c = temperature ? static_cast<float>(value.ref_temp_c) : 0.0F;
  rec.g_mps2 = static_cast<float>(value.g_mps2);
  rec.calibrated_unix_s = value.calibrated_unix_s;
  return rec;
}

drivers::CalibrationState state_of(const proto::CalInfo& info) {
  drivers::CalibrationState st;
  st.has_calibration = info.has_record;
  if (!info.has_record) return st;
  const cal_record& rec = info.record;
  st.generation = info.generation;
  st.location = "flash slot " + std::to_string(info.active_slot);
  auto& v = st.value;
  v.model = "none";
  for (const auto& m : kModels) {
    if (m.id == rec.model_id) v.model = std::string(m.name);
  }
  if ((rec.flags & CAL_FLAG_TEMPERATURE) != 0) v.model += "+t";
  for (std::size_t i = 0; i < 9; ++i) v.matrix[i] = rec.matrix[i];
  for (std::size_t i = 0; i < 3; ++i) {
    v.bias[i] = rec.bias[i];
    v.quadratic[i] = rec.quadratic[i];
    v.bias_tc[i] = rec.bias_tc[i];
    v.scale_tc[i] = rec.scale_tc[i];
  }
  v.ref_temp_c = rec.ref_temp_c;
  v.g_mps2 = rec.g_mps2;
  v.calibrated_unix_s = rec.calibrated_unix_s;
  return st;
}

bool DeviceCommitTarget::can_store() const { return device_->capabilities().flash_calibration; }
bool DeviceCommitTarget::can_apply() const { return device_->capabilities().calibrated_output; }

Result<drivers::CalibrationState> DeviceCommitTarget::read() {
  auto info = device_->read_calibration();
  if (!info) return std::unexpected(info.error());
  return state_of(*info);
}

Result<drivers::CalibrationState> DeviceCommitTarget::write(const drivers::Calibration& value,
                                                            std::uint32_t generation) {
  auto rec = record_of(value, generation);
  if (!rec) return fail(rec.error().code, "stage: " + rec.error().message);
  auto info = device_->write_calibration(*rec);
  if (!info) return fail(info.error().code, step_of(info.error().message) + ": " + info.error().message);
  return state_of(*info);
}

Result<drivers::CalibrationState> DeviceCommitTarget::revert(std::uint32_t generation) {
  auto info = device_->revert_calibration(generation);
  if (!info) return std::unexpected(info.error());
  return state_of(*info);
}

Result<void> DeviceCommitTarget::set_output(drivers::OutputMode mode) {
  return device_->set_output_mode(mode == drivers::OutputMode::kCalibrated ? proto::OutputMode::kCalibrated
                                                                           : proto::OutputMode::kRaw);
}

}  // namespace calib::flash
