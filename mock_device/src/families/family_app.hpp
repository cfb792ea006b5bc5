// SPDX-License-Identifier: MIT
// mock_device --family x-imu3|mavlink-ardupilot|mavlink-px4|witmotion: one simulated
// third-party device on a pty (--pty), moved by the shared rig (--rig), its truth written
// to --truth-out, its settings persisted in --flash, statistics in --stats-out; one
// single-threaded poll loop until SIGINT/SIGTERM, as for calibd-wire devices.
#pragma once

#include "options.hpp"

namespace calib::mock::families {

int run_family_mock(const Options& options);

}  // namespace calib::mock::families
