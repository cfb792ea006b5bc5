// SPDX-License-Identifier: MIT
// CLI11 definition and validation of the mock_device options (see options.hpp).
#include "options.hpp"

#include <CLI/CLI.hpp>
#include <iostream>

namespace calib::mock {

Result<Options> parse_options(int argc, char** argv, int& exit_status) {
  Options o;
  CLI::App app{"mock_device: a simulated IMU speaking the calibd wire protocol over a pty"};
  app.add_option("--pty", o.pty, "symlink to the pty slave (fixture: PATH0..PATH{N-1})");
  app.add_option("--rig", o.rig, "rig control Unix socket (proto/rig/README.md)");
  app.add_option("--seed", o.seed, "seed of the truth, noise and rig");
  app.add_option("--truth", o.truth_in, "read the truth (JSON object, or array in fixture mode)");
  app.add_option("--truth-out", o.truth_out, "write the truth as JSON");
  app.add_option("--rate", o.rate_hz, "power-on output data rate, Hz")
      ->check(CLI::IsMember({25, 50, 100, 200, 400, 800, 1000, 1600, 2000, 3200, 4000, 8000}));
  app.add_option("--noise-ug-rthz", o.noise_ug_rthz, "white noise density, µg/√Hz")->check(CLI::Range(0.0, 1e5));
  app.add_option("--flash", o.flash, "flash image file, created erased (fixture: FILE0..)");
  app.add_option("--program-unit", o.program_unit, "flash program unit, bytes")
      ->check(CLI::IsMember({1, 2, 4, 8, 16, 32, 64, 128, 256}));
  app.add_option("--corrupt-rate", o.corrupt_rate, "per-byte bit-flip probability")->check(CLI::Range(0.0, 1.0));
  app.add_option("--garbage-rate", o.garbage_rate, "per-frame garbage burst probability")->check(CLI::Range(0.0, 1.0));
  app.add_option("--drop-rate", o.drop_rate, "per-frame drop probability")->check(CLI::Range(0.0, 1.0));
  app.add_flag("--nak-writes", o.nak_writes, "refuse CAL_STAGE / CAL_COMMIT / CAL_REVERT");
  app.add_option("--fail-cal-step", o.fail_cal_step, "make one calibration step fail")
      ->check(CLI::IsMember({"none", "readback", "commit", "confirm", "output", "apply"}));
  app.add_flag("--silent-cal-read", o.silent_cal_read, "never answer CAL_READ (a silent device)");
  app.add_option("--power-cut-at-op", o.power_cut_at_op, "end abruptly at the N-th flash program/erase op");
  app.add_option("--torn", o.torn, "how the cut op is torn")
      ->check(CLI::IsMember({"none", "one-bit", "all-but-one-bit"}));
  app.add_option("--stats-out", o.stats_out, "write statistics JSON");
  app.add_option("--fixture", o.fixture, "N devices on one fixture")->check(CLI::Range(1, 16));
  app.add_option("--fault-device", o.fault_device, "restrict the fault flags to device I");
  app.add_option("--replay", o.replay, "replay a recorded traffic log instead of simulating");
  app.add_option("--record", o.record, "record device 0's traffic to FILE");
  app.add_option("--scenario", o.scenario, "scenario text for the --record header");
  app.add_option("--range-g", o.range_g, "accelerometer full scale, ±g")->check(CLI::Range(1.0, 64.0));
  app.add_option("--counts-per-g", o.counts_per_g, "nominal sensitivity (default 32768/range)")
      ->check(CLI::Range(0.0, 1e7));
  app.add_flag("--gyro", o.gyro, "add a gyro channel");
  app.add_flag("--temperature", o.temperature, "add a temperature channel and temperature coefficients");
  app.add_option("--temp-start-c", o.temp_start_c, "temperature at start, °C");
  app.add_option("--temp-drift-c-per-min", o.temp_drift_c_per_min, "temperature drift, °C/min");
  app.add_flag("--quadratic", o.quadratic, "add per-axis quadratic terms to the truth");
  app.add_option("--housing-rotation-deg", o.housing_rotation_deg, "sensor-to-housing rotation angle")
      ->check(CLI::Range(0.0, 180.0));
  app.add_option("--mounting-rotation-deg", o.mounting_rotation_deg, "fixture mode: mounting rotation angle")
      ->check(CLI::Range(0.0, 180.0));
  app.add_option("--tilt-error-deg", o.tilt_error_deg, "initial rig placement tilt error")
      ->check(CLI::Range(0.0, 45.0));
  app.add_option("--tremor-mps2", o.tremor_mps2, "initial background tremor RMS")->check(CLI::Range(0.0, 50.0));
  app.add_option("--g", o.g_mps2, "local gravity, m/s²")->check(CLI::Range(9.7, 9.9));
  app.add_option("--family", o.family, "protocol spoken on the pty (default calibd-wire)")
      ->check(CLI::IsMember({"calibd-wire", "x-imu3", "mavlink-ardupilot", "mavlink-px4", "witmotion"}));
  app.add_option("--imus", o.imus, "mavlink families: IMU instances on the board")->check(CLI::Range(1, 3));
  app.add_option("--lost-reply-rate", o.lost_reply_rate, "families: probability a reply/echo is lost")
      ->check(CLI::Range(0.0, 1.0));
  app.add_option("--reset-at-write", o.reset_at_write, "families: the device resets at the N-th write");
  app.add_option("--lost-param-echo", o.lost_param_echo,
                 "mavlink: from the N-th PARAM_SET on, sets of that parameter are applied but never echoed");
  app.add_option("--witmotion-offset-lsb-counts", o.witmotion_offset_lsb_counts,
                 "witmotion: counts per offset-register LSB (undocumented on real devices)")
      ->check(CLI::Range(0.01, 100.0));
  app.add_option("--ximu3-lost-echoes-at-write", o.ximu3_lost_echoes_at_write,
                 "x-imu3: the echoes of the N-th write (a setting or save) and of the next one are lost; both "
                 "take effect");
  app.add_option("--witmotion-offsets", o.witmotion_offsets,
                 "witmotion: initial offset registers X,Y,Z (default: an earlier calibration's, near the bias)")
      ->expected(3)
      ->delimiter(',')
      ->check(CLI::Range(-32768, 32767));
  app.add_option("--witmotion-z-offset-lsb-counts", o.witmotion_z_offset_lsb_counts,
                 "witmotion: counts per LSB of the Z offset register, when it differs from X and Y (a fault)")
      ->check(CLI::Range(0.01, 100.0));
  app.add_option("--witmotion-lose-offset-write", o.witmotion_lose_offset_write,
                 "witmotion: the N-th offset-register write never arrives (no ACK: only a read back shows it)");
  const auto identity_text = [](const std::string& v) {
    return v.size() < 24 ? std::string() : std::string("at most 23 bytes (INFO char[24])");
  };
  app.add_option("--vendor", o.vendor, "INFO vendor string, sent verbatim (any bytes; tests of hostile devices)")
      ->check(identity_text);
  app.add_option("--model", o.model, "INFO model string, sent verbatim")->check(identity_text);
  app.add_option("--firmware", o.firmware, "INFO firmware string, sent verbatim")->check(identity_text);
  app.add_option("--declared-rate", o.declared_rate_hz,
                 "rate INFO declares, Hz, while streaming at --rate (0: the real rate)");
  auto* stuck = app.add_option("--stuck-accel-counts", o.stuck_accel_counts,
                               "every sample's accel reads this many counts on all three axes");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    exit_status = app.exit(e);
    return fail(ErrorCode::kInvalidArgument, e.what());
  }
  o.stuck_accel = stuck->count() > 0;
  if (o.fault_device < -1 || o.fault_device >= o.fixture) {
    exit_status = 2;
    std::cerr << "--fault-device must be in [0, --fixture)\n";
    return fail(ErrorCode::kInvalidArgument, "--fault-device out of range");
  }
  if (!o.replay.empty() && o.fixture != 1) {
    exit_status = 2;
    std::cerr << "--replay simulates one device; drop --fixture\n";
    return fail(ErrorCode::kInvalidArgument, "--replay with --fixture");
  }
  if (o.family != "calibd-wire" && (o.fixture != 1 || !o.replay.empty() || !o.record.empty())) {
    exit_status = 2;
    std::cerr << "--family " << o.family << " simulates one device: drop --fixture, --replay and --record\n";
    return fail(ErrorCode::kInvalidArgument, "--family with --fixture/--replay/--record");
  }
  if (o.counts_per_g <= 0.0) o.counts_per_g = 32768.0 / o.range_g;
  return o;
}

}  // namespace calib::mock
