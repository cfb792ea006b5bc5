// SPDX-License-Identifier: MIT
// The WitMotion device (witmotion_device.cpp) and the mapping between its accel offset
// registers and the family-neutral Calibration (calibration_mapping.cpp).
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <string>

#include "calib/drivers/device.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers::witmotion {

struct WitMotionOptions {
  std::string serial;              // required: the protocol carries no serial number
  double offset_lsb_counts = 0.0;  // counts per offset-register LSB (0: not known, samples keep the device's offsets)
  int reply_ms = 500;              // a register read must be answered within this
  bool max_rate = true;            // raise RRATE to the highest the baud carries (save + restart)
};

Result<std::unique_ptr<Device>> open_witmotion_device(std::unique_ptr<Transport> transport, WitMotionOptions options);

// What the offset registers hold, as a Calibration: bias_i = offset_i · offset_lsb_counts
// (counts), K = diag(g / counts_per_g) nominal. With the unit unknown (0) the state has no
// value and says so in `location`.
CalibrationState calibration_from_offsets(const std::array<std::int16_t, 3>& offsets, double offset_lsb_counts,
                                          double counts_per_g);
// Only the bias fits the device; everything else stays host-side.
StoragePlan plan_offsets_only(const Calibration& wanted);

}  // namespace calib::drivers::witmotion
