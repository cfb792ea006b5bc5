// SPDX-License-Identifier: MIT
// WitMotion: the accel offset registers (AXOFFSET..AZOFFSET, int16, output = measured −
// offset, unit measured per device) as the family-neutral Calibration, and what of a wanted
// calibration the device can hold (the bias only: there are no scale or misalignment
// registers).
#include <cstdio>

#include "calib/drivers/units.hpp"
#include "witmotion/witmotion_device.hpp"

namespace calib::drivers::witmotion {

CalibrationState calibration_from_offsets(const std::array<std::int16_t, 3>& offsets, double offset_lsb_counts,
                                          double counts_per_g) {
  CalibrationState st;
  char where[160];
  std::snprintf(where, sizeof where, "offset registers 0x05-0x07 = %d %d %d LSB", offsets[0], offsets[1], offsets[2]);
  st.location = where;
  st.has_calibration = offsets != std::array<std::int16_t, 3>{};
  if (!(offset_lsb_counts > 0.0)) {
    st.location += " (register unit not measured: set offset_lsb_counts)";
    return st;
  }
  st.value.model = "m6";
  const double k = counts_per_g > 0.0 ? kStandardGravityMps2 / counts_per_g : 0.0;
  st.value.matrix = {k, 0, 0, 0, k, 0, 0, 0, k};
  for (std::size_t i = 0; i < 3; ++i) st.value.bias[i] = offsets[i] * offset_lsb_counts;
  st.value.g_mps2 = kStandardGravityMps2;
  return st;
}

StoragePlan plan_offsets_only(const Calibration& wanted) {
  StoragePlan plan;
  plan.on_device.model = "m6";
  plan.on_device.bias = wanted.bias;
  plan.on_device.g_mps2 = wanted.g_mps2;
  plan.complete = false;
  plan.host_side = "scale and misalignment (K), quadratic and temperature terms: the device has offset registers only";
  return plan;
}

}  // namespace calib::drivers::witmotion
