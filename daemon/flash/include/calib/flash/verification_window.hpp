// SPDX-License-Identifier: MIT
// The verification pose after a flash write: averages still, calibrated output (µm/s² on the
// wire) and judges ‖ā‖ ≈ g with flash::check_verification.
//
// Problem: right after the output-mode switch a few raw samples may still arrive, and the
// fixture may be bumped; only samples flagged calibrated count, and a moving block restarts
// the average so a bump cannot pass or fail the check.
#pragma once

#include <memory>
#include <optional>

#include "calib/flash/verification.hpp"
#include "calib/signal/still_detector.hpp"

namespace calib::flash {

class VerificationWindow {
 public:
  // still_ceiling_mps2: no block with a larger σ counts as still.
  VerificationWindow(double rate_hz, double verify_s, double block_s, double still_factor, double still_ceiling_mps2);

  // Feeds one sample; returns the verdict once verify_s of still calibrated output is in.
  std::optional<flash::VerifyCheck> push(const drivers::Sample& s, const solver::CalibrationResult& result);

 private:
  signal::StillDetector detector_;
  signal::BlockStats acc_;
  int needed_ = 0;
};

}  // namespace calib::flash
