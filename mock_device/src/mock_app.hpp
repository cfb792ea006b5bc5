// SPDX-License-Identifier: MIT
// The mock_device process: builds the devices (or the replayer), the rig and its socket
// from the options, writes the truth, then runs one single-threaded poll loop that
// services ptys, the rig socket and sample deadlines until SIGINT/SIGTERM.
#pragma once

#include "options.hpp"

namespace calib::mock {

// Returns the process exit status.
int run_mock(const Options& options);

}  // namespace calib::mock
