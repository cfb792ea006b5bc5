// SPDX-License-Identifier: MIT
// Command-line options of mock_device (every option is documented in docs/mock-device.md).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "nor_flash.hpp"

namespace calib::mock {

struct Options {
  std::string pty;  // symlink path (fixture: PATH0..PATH{N-1})
  std::string rig;  // rig Unix socket
  std::uint64_t seed = 1;
  std::string truth_in;   // --truth FILE
  std::string truth_out;  // --truth-out FILE
  std::uint32_t rate_hz = 100;
  double noise_ug_rthz = 150.0;
  std::string flash;  // flash image (fixture: FILE0..)
  std::uint32_t program_unit = 16;
  double corrupt_rate = 0.0;
  double garbage_rate = 0.0;
  double drop_rate = 0.0;
  bool nak_writes = false;
  std::string fail_cal_step = "none";  // none, readback, commit, confirm, output, apply
  bool silent_cal_read = false;        // CAL_READ is never answered
  std::uint64_t power_cut_at_op = 0;   // 0: never
  std::string torn = "none";
  std::string stats_out;
  int fixture = 1;
  int fault_device = -1;  // -1: every device
  std::string replay;
  std::string record;
  std::string scenario = "interactive session";
  double range_g = 16.0;
  double counts_per_g = 0.0;  // 0: 32768 / range_g
  bool gyro = false;
  bool temperature = false;
  double temp_start_c = 25.0;
  double temp_drift_c_per_min = 0.0;
  bool quadratic = false;
  double housing_rotation_deg = 0.0;
  double mounting_rotation_deg = 3.0;  // fixture mode only
  double tilt_error_deg = 0.0;
  double tremor_mps2 = 0.0;
  double g_mps2 = 9.80665;
  // Third-party device simulators (docs/devices/): the protocol spoken on the pty.
  std::string family = "calibd-wire";
  int imus = 1;                                // MAVLink boards: IMU instances
  double lost_reply_rate = 0.0;                // families: replies/echoes swallowed
  std::uint64_t reset_at_write = 0;            // families: reset at the N-th write (0: never)
  std::uint64_t lost_param_echo = 0;           // mavlink: the N-th PARAM_SET's parameter never echoes a set (0: never)
  double witmotion_offset_lsb_counts = 2.048;  // WitMotion: counts per offset-register LSB
  std::uint64_t ximu3_lost_echoes_at_write = 0;   // x-IMU3: the echoes of writes N and N+1 are lost (0: never)
  std::vector<int> witmotion_offsets;             // WitMotion: initial offset registers (empty: near the bias)
  double witmotion_z_offset_lsb_counts = 0.0;     // WitMotion: the Z register's unit when it differs (0: same)
  std::uint64_t witmotion_lose_offset_write = 0;  // WitMotion: the N-th offset-register write is lost
  // Hostile / absurd devices (calibd-wire): identity strings sent verbatim (empty: default),
  // a rate INFO declares instead of the real one, a constant accel reading in counts.
  std::string vendor;
  std::string model;
  std::string firmware;
  std::uint32_t declared_rate_hz = 0;  // 0: INFO reports the real rate
  bool stuck_accel = false;
  std::int32_t stuck_accel_counts = 0;
};

// Parses argv; on --help or an error returns the exit status to use (0 for --help).
Result<Options> parse_options(int argc, char** argv, int& exit_status);

inline constexpr int kExitPowerCut = 75;  // the simulated power cut (--power-cut-at-op)

}  // namespace calib::mock
