// SPDX-License-Identifier: MIT
// The "calibd-wire" device family: the calibd wire protocol (proto/wire) over any Transport.
//
// One reader thread per device, started by open_wire_device() and stopped by the
// destructor, reads the transport, decodes frames, pushes samples into the attached ring
// (only while streaming) and routes replies to the calling thread through a mailbox keyed
// by request sequence number. Requests block the caller up to their deadline and are
// retransmitted with the same sequence number on timeout (every request is safe to repeat).
#pragma once

#include <memory>

#include "calib/drivers/device.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers {

struct WireOptions {
  // Defaults are the host timeouts of proto/wire/README.md §6.
  int probe_timeout_ms = 250;    // per GET_INFO attempt
  int probe_attempts = 4;        // first try + 3 retransmissions
  int request_timeout_ms = 250;  // per attempt of an ordinary request
  int request_retries = 3;       // retransmissions (same seq) of a request
  int flash_timeout_ms = 3000;   // CAL_COMMIT / CAL_CONFIRM (flash erase + program)
  int write_timeout_ms = 500;    // transport write deadline
};

// Opens the transport (if needed), starts the reader thread and probes the device with
// GET_INFO. Garbage before the first valid frame is discarded by the decoder.
Result<std::unique_ptr<Device>> open_wire_device(std::unique_ptr<Transport> transport, WireOptions options = {});

}  // namespace calib::drivers
