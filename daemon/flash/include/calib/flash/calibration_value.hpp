// SPDX-License-Identifier: MIT
// The solver's CalibrationResult as the family-neutral drivers::Calibration the commit flow
// writes, and a device's CalibrationState as the io.calibd Calibration object and back. Pure.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "calib/drivers/calibration.hpp"
#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::flash {

// Fails for non-finite parameters or values a float32 record cannot hold (|v| ≥ 3e38).
Result<drivers::Calibration> calibration_from_result(const solver::CalibrationResult& result, std::uint64_t unix_s);

// io.calibd Calibration: {generation, model, matrix, bias, quadratic?, ref_temp_c?, bias_tc?,
// scale_tc?, g_mps2, calibrated_unix_s}; null when the device has no calibration. "model"
// is the base model ("m9"); the optional terms are null unless the model has them.
nlohmann::json calibration_json(const drivers::CalibrationState& state);

// The inverse of calibration_json (an archived or exported object; null: no calibration);
// kCorrupt when a field is missing or not a number. `location` is not part of the object.
Result<drivers::CalibrationState> calibration_state_from_json(const nlohmann::json& j);

}  // namespace calib::flash
