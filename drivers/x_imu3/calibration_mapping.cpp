// SPDX-License-Identifier: MIT
// x-IMU3: the three factory calibration settings (accelerometer_misalignment M,
// accelerometer_sensitivity s, accelerometer_offset b in g) as the family-neutral
// Calibration, and what of a wanted calibration the device can hold (K and b; the quadratic
// and temperature terms stay host-side).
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

StoragePlan plan_settings(const Calibration& wanted) {
  StoragePlan plan;
  plan.on_device = wanted;
  plan.on_device.quadratic = {};
  plan.on_device.bias_tc = {};
  plan.on_device.scale_tc = {};
  plan.complete = plan.on_device == wanted;
  if (!plan.complete) plan.host_side = "quadratic and temperature terms (the device holds M, s and b only)";
  return plan;
}

}  // namespace calib::drivers::ximu3
