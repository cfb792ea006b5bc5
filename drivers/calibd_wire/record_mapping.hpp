// SPDX-License-Identifier: MIT
// calibd-wire's mapping between the family-neutral Calibration (calib/drivers/calibration.hpp)
// and the flash record its devices store (proto/cal_record.h).
//
// What a cal_record cannot store, and how the mapping says so (plan_record_storage):
//   - doubles become float32: values are rounded, values outside ±3e38 or non-finite are
//     refused (record_from_calibration fails naming the field);
//   - terms the model does not carry: the record's flags come from the model name (a "q"
//     model carries quadratic terms, a "+t" suffix the temperature terms); a non-zero term the
//     model has no flag for is not stored and is named in StoragePlan::host_side;
//   - an unknown model name cannot be stored at all.
// Model names: m6, m9, m12, m9q, m12q, each optionally followed by "+t" (temperature terms), as the solver names them.
#pragma once

#include <cstdint>
#include <string>

#include "calib/drivers/calibration.hpp"
#include "calib/proto/cal_record.h"
#include "calib/proto/wire.hpp"
#include "calib/result.hpp"

namespace calib::drivers::wire {

// The record that holds `value` as `generation`. Fails for an unknown model or a value that
// does not fit a float32.
Result<cal_record> record_from_calibration(const Calibration& value, std::uint32_t generation);
// The value a record holds (model name rebuilt from model_id and flags).
Calibration calibration_from_record(const cal_record& record);
// What a device applies, from its CAL_INFO reply.
CalibrationState state_from_cal_info(const proto::CalInfo& info);
// What of `wanted` a record can hold: on_device is `wanted` with the terms the model does not
// carry zeroed and every number rounded to float32.
StoragePlan plan_record_storage(const Calibration& wanted);

}  // namespace calib::drivers::wire
