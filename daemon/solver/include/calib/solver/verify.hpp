// SPDX-License-Identifier: MIT
// Checking an existing calibration against new still poses (the verification pose after a flash
// write, or `calibctl solve` output applied to another recording): every pose's calibrated norm
// must be g within the tolerance. Catches a calibration that is wrong for this sensor (a scale
// off by 2 % is 20 mg on that axis), which a fresh fit on the same data cannot show.
#pragma once

#include <span>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver {

struct Verification {
  std::vector<double> error_mg;  // per pose: ‖a‖ − g in mg
  double rms_mg = 0.0;
  double max_abs_mg = 0.0;
  double allowed_mg = 0.0;  // tolerance plus 3 σ of each pose mean's white noise (largest)
  bool accepted = false;
  std::vector<Reason> reasons;  // calibration_mismatch
};

// a = K(u − b) (+ q, +t terms of `cal`) on each pose mean; rejects when any |‖a‖ − g| exceeds
// tolerance_mg + 3σ of that pose's mean. Error: no poses or a non-finite calibration.
Result<Verification> verify_calibration(const CalibrationResult& cal, std::span<const PoseWindow> poses, double g_mps2,
                                        double tolerance_mg);

}  // namespace calib::solver
