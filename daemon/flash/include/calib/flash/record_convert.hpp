// Conversions between the solver's CalibrationResult, the flash record (cal_record) and the
// control protocol's Calibration object. Pure functions.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>

#include "calib/drivers/calibration.hpp"
#include "calib/proto/cal_record.h"
#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::flash {

// The record that makes the device apply `result`; generation and timestamp as given.
// Fails for non-finite parameters or values that do not survive the float conversion.
Result<cal_record> record_from_result(const solver::CalibrationResult& result,
                                      std::uint32_t generation, std::uint64_t unix_s);

// io.calibd Calibration: {generation, model, matrix, bias, quadratic?, ref_temp_c?, bias_tc?, scale_tc?}.
nlohmann::json calibration_json(const cal_record& record);
// null when the device has no record.
nlohmann::json calibration_json(const drivers::CalibrationState& state);

}  // namespace calib::flash
