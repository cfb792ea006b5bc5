// SPDX-License-Identifier: MIT
// The verdict of the verification pose after a flash write: does the device's own calibrated
// output, held still, have the norm of gravity within what the fit's noise and uncertainty
// allow? Pure function.
#pragma once

#include <Eigen/Core>

#include "calib/solver/types.hpp"

namespace calib::flash {

struct VerifyCheck {
  double norm_mps2 = 0.0;       // ‖mean calibrated output‖
  double error_mps2 = 0.0;      // norm − g
  double tolerance_mps2 = 0.0;  // noise-derived
  int n = 0;
  bool passed = false;
};

// |‖ā‖ − g| ≤ tolerance with
//   tolerance = k · sqrt(σ_n²/n + rms_fit² + σ_param²) + 1e-5·g
// σ_n: per-sample noise along the gravity direction (from `cov_mps2`); rms_fit: the fit's
// RMS norm residual (model error the verification pose can show); σ_param: norm error the
// parameters' 1σ implies; 1e-5·g covers the float32 record. k defaults to 4. A term the
// result does not carry (e.g. a hand-made calibration file without uncertainties) counts 0,
// so the tolerance is always a finite number.
VerifyCheck check_verification(const Eigen::Vector3d& mean_mps2, const Eigen::Matrix3d& cov_mps2, int n,
                               const solver::CalibrationResult& result, double k = 4.0);

}  // namespace calib::flash
