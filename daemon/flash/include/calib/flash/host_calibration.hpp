// SPDX-License-Identifier: MIT
// The host-side remainder of a fit: what of the fitted model F a device could not store.
//
// Problem: a MAVLink board or a WitMotion IMU holds only part of the fit (offsets and scales,
// offsets only), an x-IMU3 holds K and b but no quadratic or temperature terms, a
// text-stream board holds nothing. The device applies its part D (in its own number format:
// float32 parameters, int16 registers), so the rest must be applied by calibd on the device's
// output y = D(u). The remainder is computed against D *as read back from the device*, so
// the rounding of the device's format is absorbed by the host part and H ∘ D = F holds:
//
//     y = D(u) = K_d · (u − b_d)                 (device part, affine, m/s²)
//     a = H(y) = F(D⁻¹(y)),  D⁻¹(y) = K_d⁻¹ · y + b_d
//
// For an affine F the remainder is itself affine: a = K_h · (y − b_h) with K_h = K · K_d⁻¹
// and b_h = K_d · (b − b_d) (m/s²), which is what device-info shows. Quadratic and temperature
// terms of F are applied through D⁻¹. A device that holds nothing has D = none: H = F on
// the raw counts. Pure functions.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calib/drivers/calibration.hpp"
#include "calib/drivers/sample.hpp"
#include "calib/flash/board_fit.hpp"
#include "calib/result.hpp"

namespace calib::flash {

struct HostCalibration {
  drivers::Calibration fit;                       // F, the whole fitted model (counts → m/s²)
  std::optional<drivers::Calibration> on_device;  // D as read back; none: the device holds nothing
  std::string host_side;                          // what stays host-side, in words (StoragePlan::host_side)
  std::string session;                            // the session that made the fit (empty: a direct write)
  std::uint64_t since_unix_s = 0;                 // when the remainder was stored
  std::optional<BoardFitReport> board_fit;        // the board's own fit (board_fit.hpp), when one was made
  bool operator==(const HostCalibration&) const = default;
};

// The affine part of H: a = matrix · (y − bias_mps2); identity and zero when D = F.
struct HostRemainder {
  Eigen::Matrix3d matrix = Eigen::Matrix3d::Identity();
  Eigen::Vector3d bias = Eigen::Vector3d::Zero();  // m/s² (counts when the device holds nothing)
};

// Checks that D is affine and invertible and F finite; the error says which.
Result<HostCalibration> make_host_calibration(const drivers::Calibration& fit,
                                              std::optional<drivers::Calibration> on_device, std::string host_side,
                                              std::string session, std::uint64_t since_unix_s);

// The canonical model a = K(T)·(ũ + q∘ũ²), ũ = u − b(T) at temperature temp_c.
Eigen::Vector3d apply_model(const drivers::Calibration& c, const Eigen::Vector3d& u, double temp_c);

// H on the device's output y (m/s², or raw counts when the device holds nothing).
Eigen::Vector3d apply_host_part(const HostCalibration& h, const Eigen::Vector3d& y, double temp_c);

HostRemainder host_remainder(const HostCalibration& h);

// A raw sample (counts, as the driver delivers it) corrected by the device part and then
// the host part: accel in µm/s², kSampleCalibrated set. Without a temperature the fit's
// reference temperature is used.
drivers::Sample host_calibrated_sample(const HostCalibration& h, const drivers::Sample& raw);

// What a device can hold, in words for the operator ("offsets, per-axis scales"), from the
// part StoragePlan::on_device keeps of a model with every term (probe_model()).
std::string stored_terms(const drivers::StoragePlan& plan);
// A model with every term non-zero (full K, b, q, temperature terms): plan_storage() of it
// says what of any fit a device can hold.
drivers::Calibration probe_model();

// io.calibd HostCalibration: {since_unix_s, session, host_side, on_device, fit, remainder, board_fit};
// the store keeps the same JSON (host_calibration_from_json reads it back exactly).
nlohmann::json host_calibration_json(const HostCalibration& h);
Result<HostCalibration> host_calibration_from_json(const nlohmann::json& j);

}  // namespace calib::flash
