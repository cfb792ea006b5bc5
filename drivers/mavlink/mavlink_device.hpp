// SPDX-License-Identifier: MIT
// The MAVLink flight-controller device, one IMU instance of a board (mavlink_device.cpp), and
// the mapping between the board's accel parameters and the family-neutral Calibration
// (calibration_mapping.cpp).
#pragma once

#include <memory>
#include <string>

#include "calib/drivers/device.hpp"
#include "calib/drivers/transport.hpp"
#include "mavlink/params.hpp"

namespace calib::drivers::mavlink {

struct MavlinkOptions {
  std::string serial;           // empty: "<autopilot>-<sysid>-imu<n>-<accel id>" from the board
  int imu = 0;                  // IMU instance 0..2
  std::uint32_t rate_hz = 100;  // requested with SET_MESSAGE_INTERVAL when streaming starts
  double counts_per_g = 1e6;    // fixed point of the de-calibrated accel in Sample
  int reply_ms = 1000;          // heartbeat / PARAM_VALUE / COMMAND_ACK wait (re-sent 3 times)
};

// Waits for the heartbeat of an ArduPilot or PX4 autopilot (which decides the parameter names
// and the IMU message), reads the instance's parameters and its accel id.
Result<std::unique_ptr<Device>> open_mavlink_device(std::unique_ptr<Transport> transport, MavlinkOptions options);

// The board corrects a = (raw − offset) ∘ scale (m/s²); with raw = u·unit (unit = g/counts_per_g):
// K = diag(scale·unit), b = offset/unit (counts).
Calibration calibration_from_board(const BoardAccelCal& cal, double counts_per_g);
// The inverse for writing: scale_i = K_ii/unit, offset_i = b_i·unit (kInvalidArgument for a
// non-finite or non-positive scale). Off-diagonal and higher terms are ignored (plan_board).
Result<BoardAccelCal> board_params_for(const Calibration& value, double counts_per_g);
// Offsets and per-axis scales fit the board; misalignment, quadratic and temperature terms do not.
StoragePlan plan_board(const Calibration& wanted);

}  // namespace calib::drivers::mavlink
