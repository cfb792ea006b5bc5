// SPDX-License-Identifier: MIT
// MAVLink boards: the accel offset (m/s²) and per-axis scale parameters as the family-neutral
// Calibration, and what of a wanted calibration a board can hold (the m6 part: diagonal K
// and b; the misalignment and higher terms stay host-side).
#include <cmath>
#include <string>

#include "calib/drivers/units.hpp"
#include "mavlink/mavlink_device.hpp"

namespace calib::drivers::mavlink {

Calibration calibration_from_board(const BoardAccelCal& cal, double counts_per_g) {
  const double unit = kStandardGravityMps2 / counts_per_g;
  Calibration c;
  c.model = "m6";
  for (std::size_t i = 0; i < 3; ++i) {
    c.matrix[4 * i] = cal.scale[i] * unit;
    c.bias[i] = cal.offset_mps2[i] / unit;
  }
  c.g_mps2 = kStandardGravityMps2;
  return c;
}

Result<BoardAccelCal> board_params_for(const Calibration& value, double counts_per_g) {
  const double unit = kStandardGravityMps2 / counts_per_g;
  BoardAccelCal cal;
  for (std::size_t i = 0; i < 3; ++i) {
    cal.scale[i] = value.matrix[4 * i] / unit;
    cal.offset_mps2[i] = value.bias[i] * unit;
    if (!std::isfinite(cal.scale[i]) || !(cal.scale[i] > 0.0) || !std::isfinite(cal.offset_mps2[i])) {
      return fail(ErrorCode::kInvalidArgument, "axis " + std::to_string(i) + ": scale or offset not representable");
    }
  }
  return cal;
}

StoragePlan plan_board(const Calibration& wanted) {
  StoragePlan plan;
  plan.on_device.model = "m6";
  for (std::size_t i = 0; i < 3; ++i) plan.on_device.matrix[4 * i] = wanted.matrix[4 * i];
  plan.on_device.bias = wanted.bias;
  plan.on_device.g_mps2 = wanted.g_mps2;
  plan.on_device.calibrated_unix_s = wanted.calibrated_unix_s;
  plan.complete = false;
  plan.board_model = "m6";  // the session fits m6 for the board (on_device above: a fallback)
  plan.host_side =
      "misalignment (off-diagonal K), quadratic and temperature terms: the board stores offsets and "
      "per-axis scales only";
  return plan;
}

}  // namespace calib::drivers::mavlink
