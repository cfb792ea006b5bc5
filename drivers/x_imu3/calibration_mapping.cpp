// SPDX-License-Identifier: MIT
// x-IMU3: the three factory calibration settings (accelerometer_misalignment M,
// accelerometer_sensitivity s, accelerometer_offset b in g) as the family-neutral
// Calibration and back, and what of a wanted calibration the device can hold (K and b, as
// float; the quadratic and temperature terms and that rounding stay host-side).
#include <cmath>

#include "calib/drivers/units.hpp"
#include "x_imu3/ximu3_device.hpp"

namespace calib::drivers::ximu3 {

Calibration calibration_from_settings(const AccelCalibration& cal, double counts_per_g) {
  Calibration c;
  c.model = "m9";
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t col = 0; col < 3; ++col) {
      c.matrix[3 * r + col] =
          kStandardGravityMps2 * cal.misalignment[3 * r + col] * cal.sensitivity[col] / counts_per_g;
    }
    c.bias[r] = cal.offset_g[r] * counts_per_g;
  }
  c.g_mps2 = kStandardGravityMps2;
  return c;
}

Result<AccelCalibration> settings_from_calibration(const Calibration& c, double counts_per_g) {
  // K_g = K·counts_per_g/g (g per g), s_j = K_g[j][j], M = K_g·diag(s)⁻¹ (unit diagonal).
  AccelCalibration cal;
  for (std::size_t col = 0; col < 3; ++col) {
    cal.sensitivity[col] = c.matrix[4 * col] * counts_per_g / kStandardGravityMps2;
    if (!(cal.sensitivity[col] > 0.0) || !std::isfinite(cal.sensitivity[col])) {
      return fail(
          ErrorCode::kInvalidArgument,
          "x-imu3: the matrix's diagonal must be positive and finite (sensitivity " + std::to_string(col) + ")");
    }
  }
  for (std::size_t r = 0; r < 3; ++r) {
    for (std::size_t col = 0; col < 3; ++col) {
      cal.misalignment[3 * r + col] =
          c.matrix[3 * r + col] * counts_per_g / kStandardGravityMps2 / cal.sensitivity[col];
    }
    cal.offset_g[r] = c.bias[r] / counts_per_g;
    if (!std::isfinite(cal.offset_g[r])) return fail(ErrorCode::kInvalidArgument, "x-imu3: the offset is not finite");
  }
  for (double m : cal.misalignment) {
    if (!std::isfinite(m)) return fail(ErrorCode::kInvalidArgument, "x-imu3: the matrix is not finite");
  }
  return cal;
}

StoragePlan plan_settings(const Calibration& wanted) {
  StoragePlan plan;
  plan.on_device = wanted;
  plan.on_device.quadratic = {};
  plan.on_device.bias_tc = {};
  plan.on_device.scale_tc = {};
  // Never complete: the device keeps float settings, so the part it applies is the fit rounded;
  // the host part built against the settings as read back absorbs that rounding.
  plan.complete = false;
  plan.host_side = plan.on_device == wanted ? "the float rounding of M, s and b"
                                            : "quadratic and temperature terms, and the float rounding of M, s and b";
  return plan;
}

}  // namespace calib::drivers::ximu3
