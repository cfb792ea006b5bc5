// SPDX-License-Identifier: MIT
// The family-neutral calibration value that crosses the driver interface.
//
// Problem: every device family stores its calibration differently (calibd-wire: a CRC'd flash
// record with generations; a flight controller: offset and scale parameters; a WitMotion IMU:
// offset registers; a text-stream board: nothing). The daemon fits one canonical model
//
//     a = K · (ũ + q ∘ ũ²),   ũ = u − b(T),
//     b(T) = b + b_tc · (T − T0),   K(T) = K · diag(1 + s_tc · (T − T0))
//
// (a in m/s², u raw counts), so the driver interface carries exactly that value; each family
// maps it to what its device holds and says, through StoragePlan, what it cannot hold (that
// remainder stays host-side: stored by the daemon and applied when it serves calibrated data).
#pragma once

#include <array>
#include <cstdint>
#include <string>

namespace calib::drivers {

enum class OutputMode : std::uint8_t { kRaw = 0, kCalibrated = 1 };

struct Calibration {
  std::string model = "m9";             // solver model name: m6, m9, m12, m9q, m12q (+t)
  std::array<double, 9> matrix{};       // K, row-major, m/s² per count
  std::array<double, 3> bias{};         // b, counts
  std::array<double, 3> quadratic{};    // q, 1/count
  std::array<double, 3> bias_tc{};      // counts per °C
  std::array<double, 3> scale_tc{};     // 1/°C
  double ref_temp_c = 0.0;              // T0
  double g_mps2 = 0.0;                  // gravity the fit assumed
  std::uint64_t calibrated_unix_s = 0;  // when the fit was made
  bool operator==(const Calibration&) const = default;
};

// What a device currently applies. `generation` increases with every accepted write; families
// whose device keeps no generation report 0 and the daemon's store keeps the history.
struct CalibrationState {
  bool has_calibration = false;  // false: factory state, the device applies nothing
  std::uint32_t generation = 0;
  Calibration value{};
  std::string location;  // where it lives, for the operator: "flash slot 1", "parameters"
};

// How much of a wanted calibration a family can put on its device.
struct StoragePlan {
  Calibration on_device{};  // the part the device will hold (equal to the wanted value when complete)
  bool complete = false;    // true when the device holds everything; false: a host-side remainder
  std::string host_side;    // what stays host-side, in words ("misalignment", "quadratic terms"), empty when complete
  // The solver model the device holds ("m6"), when the session should fit it separately for
  // the device part instead of taking on_device from a richer fit (daemon/flash board_fit.hpp);
  // empty: on_device is the plan's part of the wanted value.
  std::string board_model;
};

}  // namespace calib::drivers
