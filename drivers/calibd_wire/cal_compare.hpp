// SPDX-License-Identifier: MIT
// Field-by-field comparison of calibration records, used to verify what a device read
// back after CAL_STAGE and after CAL_CONFIRM against what the host sent. Floats compare
// by bit pattern: the record travels as IEEE-754 bytes, so any difference is corruption.
#pragma once

#include <optional>
#include <string>

#include "calib/proto/cal_record.h"

namespace calib::drivers::wire {

// The first field that differs ("matrix[4]", "generation", ...), or nullopt when equal.
std::optional<std::string> first_difference(const cal_record& want, const cal_record& got);

}  // namespace calib::drivers::wire
