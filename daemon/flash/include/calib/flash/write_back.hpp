// Flash write-back orchestration, run on a worker thread (device calls block).
//
// Problem: put a new calibration into a device's flash so that a failure at any point (NAK,
// timeout, unplug, power loss, a read-back that does not match) leaves the device on its
// previous calibration, and prove afterwards that the device applies the new one.
// Steps: read the active record (its generation is the audit trail's "old") → build the new
// record with generation old+1 → Device::write_calibration (stage → read back and compare →
// commit → confirm after reload → compare; the device's two-slot store never erases the only
// valid copy) → check the confirmed generation → optionally switch to calibrated output for
// the verification pose. The verification verdict itself is check_verification(), a pure
// function; if it fails, restore_previous() writes the old parameters back as a new
// generation so the device again applies what it had before.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "calib/drivers/device.hpp"
#include "calib/proto/cal_record.h"
#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::flash {

struct WriteReport {
  std::optional<std::uint32_t> previous_generation;  // none: the device had no record
  std::optional<cal_record> previous_record;
  std::uint32_t generation = 0;                      // confirmed active generation
  cal_record record{};
};

struct WriteFailure {
  std::string step;      // "read", "stage", "readback", "commit", "confirm", "check", "record"
  Error error;
  std::optional<std::uint32_t> generation_kept;
};

// Read → write → check. Does not change the output mode.
std::expected<WriteReport, WriteFailure> write_back(drivers::Device& device,
                                                    const solver::CalibrationResult& result,
                                                    std::uint64_t unix_s);

// Writes a raw record (calibctl write --from FILE): same steps as write_back.
std::expected<WriteReport, WriteFailure> write_record(drivers::Device& device, cal_record record);

// Puts `previous` back as generation `after_generation + 1`.
Result<std::uint32_t> restore_previous(drivers::Device& device, const cal_record& previous,
                                       std::uint32_t after_generation);

struct VerifyCheck {
  double norm_mps2 = 0.0;       // ‖mean calibrated output‖
  double error_mps2 = 0.0;      // norm − g
  double tolerance_mps2 = 0.0;  // noise-derived
  int n = 0;
  bool passed = false;
};

// Verdict of a verification window of calibrated output (m/s²): |‖ā‖ − g| ≤ tolerance with
//   tolerance = k · sqrt(σ_n²/n + rms_fit² + σ_param²) + 1e-5·g
// σ_n: per-sample noise along the gravity direction (from `cov_mps2`); rms_fit: the fit's
// RMS norm residual (model error the verification pose can show); σ_param: norm error the
// parameters' 1σ implies; 1e-5·g covers the float32 record. k defaults to 4.
VerifyCheck check_verification(const Eigen::Vector3d& mean_mps2, const Eigen::Matrix3d& cov_mps2, int n,
                               const solver::CalibrationResult& result, double k = 4.0);

}  // namespace calib::flash
