// SPDX-License-Identifier: MIT
// Sub-command registration for calibctl. Each group lives in its own file; a command's
// callback stores its process exit status in `exit_code` (0 success, 1 failure, 2 usage).
#pragma once

#include <CLI/CLI.hpp>

namespace calib::calibctl {

// solve, compare, ... : work on recordings, no daemon needed.
void add_offline_commands(CLI::App& app, int& exit_code);
// devices, calibrate, attach, device-info, write, watch, result, export, sessions, abort,
// skip, redo, confirm: talk to calibd.
void add_daemon_commands(CLI::App& app, int& exit_code);
// report, history, resolve: built on the daemon's Export and DeviceHistory.
void add_report_commands(CLI::App& app, int& exit_code);

}  // namespace calib::calibctl
