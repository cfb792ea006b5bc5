// SPDX-License-Identifier: MIT
// ArduPilot/PX4 accelerometer parameter names and value conversions (see params.hpp).
#include "mavlink/params.hpp"

#include <bit>
#include <cmath>

namespace calib::drivers::mavlink {

Result<AccelParamNames> accel_param_names(Autopilot autopilot, int instance) {
  if (instance < 0 || instance >= kMaxImuInstances) {
    return fail(ErrorCode::kInvalidArgument,
                "mavlink: IMU instance must be 0.." + std::to_string(kMaxImuInstances - 1));
  }
  static constexpr std::array<char, 3> kAxes{'X', 'Y', 'Z'};
  AccelParamNames n;
  if (autopilot == Autopilot::kArduPilot) {
    const std::string acc = instance == 0 ? "INS_ACC" : "INS_ACC" + std::to_string(instance + 1);
    for (std::size_t a = 0; a < 3; ++a) {
      n.offset[a] = acc + "OFFS_" + kAxes[a];
      n.scale[a] = acc + "SCAL_" + kAxes[a];
    }
    n.id = acc + "_ID";
  } else {
    const std::string acc = "CAL_ACC" + std::to_string(instance) + "_";
    for (std::size_t a = 0; a < 3; ++a) {
      n.offset[a] = acc + kAxes[a] + "OFF";
      n.scale[a] = acc + kAxes[a] + "SCALE";
    }
    n.id = acc + "ID";
  }
  return n;
}

std::int32_t param_int_from_float(float wire, Autopilot autopilot) noexcept {
  if (autopilot == Autopilot::kPx4) return std::bit_cast<std::int32_t>(wire);
  return static_cast<std::int32_t>(std::lround(wire));
}

float param_int_to_float(std::int32_t value, Autopilot autopilot) noexcept {
  if (autopilot == Autopilot::kPx4) return std::bit_cast<float>(value);
  return static_cast<float>(value);
}

Result<std::array<double, 3>> uncorrect_accel(const std::array<double, 3>& corrected, const BoardAccelCal& cal) {
  std::array<double, 3> raw{};
  for (std::size_t i = 0; i < 3; ++i) {
    if (!(std::abs(cal.scale[i]) > 1e-6) || !std::isfinite(cal.scale[i])) {
      return fail(ErrorCode::kNumerical, "mavlink: accelerometer scale " + std::to_string(i) + " is zero");
    }
    raw[i] = corrected[i] / cal.scale[i] + cal.offset_mps2[i];
  }
  return raw;
}

std::array<double, 3> correct_accel(const std::array<double, 3>& raw, const BoardAccelCal& cal) noexcept {
  std::array<double, 3> out{};
  for (std::size_t i = 0; i < 3; ++i) out[i] = (raw[i] - cal.offset_mps2[i]) * cal.scale[i];
  return out;
}

}  // namespace calib::drivers::mavlink
