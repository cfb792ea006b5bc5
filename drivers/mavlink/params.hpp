// SPDX-License-Identifier: MIT
// Accelerometer calibration parameters of ArduPilot and PX4 boards: their names per IMU
// instance, how an integer parameter travels in PARAM_VALUE's float, and the host-side
// inversion of the board's own correction (both boards apply a = (raw − offset) ∘ scale,
// with offsets in m/s²; no misalignment term).
#pragma once

#include <array>
#include <cstdint>
#include <string>

#include "calib/result.hpp"

namespace calib::drivers::mavlink {

enum class Autopilot : std::uint8_t { kArduPilot, kPx4 };

struct AccelParamNames {
  std::array<std::string, 3> offset;  // m/s²
  std::array<std::string, 3> scale;   // unitless
  std::string id;                     // read-only on ArduPilot; binds the slot to a sensor on PX4
};

inline constexpr int kMaxImuInstances = 3;

// instance 0..2. ArduPilot: INS_ACCOFFS_X, INS_ACC2OFFS_X, INS_ACCSCAL_X, INS_ACC_ID, INS_ACC2_ID...
// PX4: CAL_ACC0_XOFF, CAL_ACC0_XSCALE, CAL_ACC0_ID...
Result<AccelParamNames> accel_param_names(Autopilot autopilot, int instance);

// Integer parameters in PARAM_VALUE/PARAM_SET: PX4 copies the int32's bytes into the float
// field ("bytewise"); ArduPilot sends the number converted to float.
std::int32_t param_int_from_float(float wire, Autopilot autopilot) noexcept;
float param_int_to_float(std::int32_t value, Autopilot autopilot) noexcept;

struct BoardAccelCal {
  std::array<double, 3> offset_mps2{0.0, 0.0, 0.0};
  std::array<double, 3> scale{1.0, 1.0, 1.0};
};

// The value before the board's correction: raw = corrected / scale + offset.
Result<std::array<double, 3>> uncorrect_accel(const std::array<double, 3>& corrected_mps2, const BoardAccelCal& cal);
// What the board sends for `raw` under `cal`: (raw − offset) ∘ scale.
std::array<double, 3> correct_accel(const std::array<double, 3>& raw_mps2, const BoardAccelCal& cal) noexcept;

}  // namespace calib::drivers::mavlink
