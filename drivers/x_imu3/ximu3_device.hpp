// SPDX-License-Identifier: MIT
// The x-IMU3 device (ximu3_device.cpp) and the mapping between the device's factory
// calibration settings and the family-neutral Calibration (calibration_mapping.cpp).
#pragma once

#include <memory>
#include <string>

#include "calib/drivers/device.hpp"
#include "calib/drivers/transport.hpp"
#include "x_imu3/commands.hpp"

namespace calib::drivers::ximu3 {

inline constexpr double kBaseRateHz = 400.0;  // the inertial divisor divides this

struct XImu3Options {
  double counts_per_g = 1e6;  // fixed point of the de-calibrated accel in Sample (g → counts)
  int reply_ms = 1000;        // a command must be echoed within this
  // Opt-in (spec option factory=1): write_calibration puts M, s and b on the device, which
  // needs factory mode (x-io: misuse "may permanently damage the device"). Without it calibd
  // writes nothing to the device and keeps the whole fit host-side.
  bool factory = false;
};

Result<std::unique_ptr<Device>> open_ximu3_device(std::unique_ptr<Transport> transport, XImu3Options options);

// The device's settings i_c = M·diag(s)·(i_u − b) (g) as the canonical a = K·(u − b_c) with
// u in counts (counts_per_g) and a in m/s²: K = g·M·diag(s)/counts_per_g, b_c = b·counts_per_g.
Calibration calibration_from_settings(const AccelCalibration& cal, double counts_per_g);
// The inverse: K_g = K·counts_per_g/g, s = diag(K_g), M = K_g·diag(s)⁻¹, b = b_c/counts_per_g
// (kInvalidArgument for a non-positive diagonal or non-finite values; quadratic and
// temperature terms are not the device's and are ignored).
Result<AccelCalibration> settings_from_calibration(const Calibration& c, double counts_per_g);
// misalignment, sensitivity and offset fit the device (as float); quadratic and temperature
// terms and the float rounding stay host-side, so the plan is never complete.
StoragePlan plan_settings(const Calibration& wanted);

}  // namespace calib::drivers::ximu3
