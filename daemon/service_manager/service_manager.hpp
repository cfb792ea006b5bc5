// SPDX-License-Identifier: MIT
// The daemon's side of systemd: socket activation, readiness, watchdog, reload and stop
// notifications (sd-daemon). Started by hand, with no NOTIFY_SOCKET and no LISTEN_FDS in its
// environment, every call here is a harmless no-op, so calibd runs the same without systemd.
//
// Contract:
//   - take_listen_socket() returns the first passed AF_UNIX stream socket (calibd.socket), once;
//     the caller owns it. Passed descriptors that are not such a socket are closed and reported.
//   - watchdog_interval() is the keep-alive period to use (half of WatchdogSec), or none.
#pragma once

#include <chrono>
#include <optional>
#include <string>
#include <string_view>

#include "calib/result.hpp"

namespace calib::service_manager {

// The socket systemd passed, if any (none: bind our own). An error when descriptors were passed
// but none is a listening AF_UNIX stream socket.
Result<std::optional<int>> take_listen_socket();

void notify_ready(std::string_view status);
void notify_reloading();
void notify_stopping();
void notify_status(std::string_view status);
void notify_watchdog();

std::optional<std::chrono::milliseconds> watchdog_interval();

}  // namespace calib::service_manager
