// SPDX-License-Identifier: MIT
// The device abstraction the daemon sees: identity, capabilities, streaming into a ring,
// and the calibration operations. One implementation per device family (drivers/<family>/).
//
// Threading: each device has one reader thread that only reads, decodes, pushes into the
// ring attached by start_stream() and routes replies (drivers start it when the device is
// opened, because probing needs it too, and stop it in the destructor; see docs/drivers.md).
// Most families derive from StreamingDevice (drivers/common/streaming_device.hpp), which owns
// that thread, the ring port and the statistics.
// Request/response calls (read_calibration, write_calibration, set_*) may be
// made from any one thread at a time while streaming; they block up to their deadline and
// must never be called on the daemon's event-loop thread.
#pragma once

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "calib/drivers/calibration.hpp"
#include "calib/drivers/sample.hpp"
#include "calib/result.hpp"

namespace calib::drivers {

struct Identity {
  std::string family;  // registry name: "calibd-wire", "text-stream", ...
  std::string vendor;
  std::string model;
  std::string serial;  // stable key for the device; never the tty name
  std::string firmware;
};

struct Capabilities {
  bool gyro = false;
  bool temperature = false;
  bool calibrated_output = false;  // device can apply its flash record to its output
  bool flash_calibration = false;  // write_calibration is supported
  std::uint16_t range_g = 0;
  double counts_per_g = 0.0;  // nominal sensitivity of the raw accel values in Sample
  std::vector<std::uint32_t> rates_hz;
  std::uint32_t rate_hz = 0;
  int flash_slots = 0;
};

struct StreamStats {
  std::uint64_t samples_received = 0;
  std::uint64_t sequence_gaps = 0;  // samples missing according to wire sequence numbers
  std::uint64_t ring_overruns = 0;
  std::uint64_t frames_rejected = 0;  // CRC/COBS/length failures
  std::uint64_t bytes_discarded = 0;
  std::uint64_t samples_out_of_range = 0;  // beyond the declared full range: dropped (also in frames_rejected)
  std::uint64_t rate_excess_windows = 0;   // 1 s windows at >= 2x the declared rate
};

class Device {
 public:
  virtual ~Device() = default;

  virtual const Identity& identity() const = 0;
  virtual const Capabilities& capabilities() const = 0;

  virtual Result<void> start_stream(SampleRing& ring) = 0;
  virtual Result<void> stop_stream() = 0;
  virtual StreamStats stats() const = 0;
  // True once the transport reported the device gone (unplugged, pty closed).
  virtual bool gone() const = 0;
  // Notes for the operator about what the device reported (escaped identity strings, a
  // stream faster than declared); empty when there is nothing to say.
  virtual std::vector<std::string> warnings() const { return {}; }

  virtual Result<void> set_rate(std::uint32_t rate_hz) = 0;
  virtual Result<void> set_output_mode(OutputMode mode) = 0;
  virtual Result<CalibrationState> read_calibration() = 0;
  // Writes `value` as generation `generation` (the caller assigns old+1). The device-level
  // steps (calibd-wire: stage → read back and compare → commit → confirm → compare) happen
  // inside; on any failure the device keeps its previous calibration and the error message
  // starts with the failing step ("stage: …", "readback: …", "commit: …", "confirm: …").
  virtual Result<CalibrationState> write_calibration(const Calibration& value, std::uint32_t generation) = 0;
  // What of `wanted` this device can hold. Default: all of it when
  // capabilities().flash_calibration, nothing otherwise.
  virtual StoragePlan plan_storage(const Calibration& wanted) const {
    StoragePlan plan;
    if (capabilities().flash_calibration) {
      plan.on_device = wanted;
      plan.complete = true;
    } else {
      plan.host_side = "everything (the device stores no calibration)";
    }
    return plan;
  }
  // Drops the active record, which must be generation `generation`, so that the device
  // applies what it applied before that record was written: the previous record, or none
  // (calibd-wire CAL_REVERT). Power-loss safe: afterwards either the dropped record or the
  // previous state is active. Families without it keep this default.
  virtual Result<CalibrationState> revert_calibration(std::uint32_t generation) {
    (void)generation;
    return fail(ErrorCode::kUnsupported, "revert: the device cannot drop its active record");
  }
};

}  // namespace calib::drivers
