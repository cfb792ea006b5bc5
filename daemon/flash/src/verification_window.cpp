// SPDX-License-Identifier: MIT
// Still-window averaging of calibrated output for the verification pose.
#include "calib/flash/verification_window.hpp"

#include <algorithm>
#include <cmath>

namespace calib::flash {
namespace {
signal::StillDetectorConfig verify_config(double block_s, double still_factor, double ceiling_mps2) {
  signal::StillDetectorConfig c;
  c.block_s = block_s;
  c.k_sigma = still_factor;
  c.ceiling_units = ceiling_mps2 * 1e6;  // calibrated samples are µm/s²
  c.floor_units = 1.0;
  return c;
}
}  // namespace

VerificationWindow::VerificationWindow(double rate_hz, double verify_s, double block_s, double still_factor,
                                       double still_ceiling_mps2)
    : detector_(verify_config(block_s, still_factor, still_ceiling_mps2), rate_hz) {
  needed_ = std::max(detector_.block_samples(), static_cast<int>(std::lround(verify_s * rate_hz)));
}

std::optional<flash::VerifyCheck> VerificationWindow::push(const drivers::Sample& s,
                                                           const solver::CalibrationResult& result) {
  if ((s.flags & drivers::kSampleCalibrated) == 0) return std::nullopt;  // switch not applied yet
  auto v = detector_.push(s);
  if (!v) return std::nullopt;
  if (!v->still) {
    acc_ = signal::BlockStats{};
    return std::nullopt;
  }
  acc_.merge(v->stats);
  if (acc_.n < needed_) return std::nullopt;
  const Eigen::Vector3d mean = acc_.mean() * 1e-6;
  const Eigen::Matrix3d cov = acc_.cov() * 1e-12;
  auto check = flash::check_verification(mean, cov, acc_.n, result);
  acc_ = signal::BlockStats{};
  return check;
}

}  // namespace calib::flash
