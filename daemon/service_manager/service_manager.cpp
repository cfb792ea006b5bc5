// SPDX-License-Identifier: MIT
// sd-daemon wrappers (see service_manager.hpp).
#include "service_manager.hpp"

#include <sys/socket.h>
#include <systemd/sd-daemon.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "calib/errno_text.hpp"

namespace calib::service_manager {

Result<std::optional<int>> take_listen_socket() {
  // unset_environment=1: children (none today) must not think the sockets are theirs.
  const int n = sd_listen_fds(1);
  if (n < 0) return std::unexpected(Error{ErrorCode::kIo, std::string("sd_listen_fds: ") + calib::errno_message(-n)});
  std::optional<int> chosen;
  for (int fd = SD_LISTEN_FDS_START; fd < SD_LISTEN_FDS_START + n; ++fd) {
    if (!chosen && sd_is_socket_unix(fd, SOCK_STREAM, 1, nullptr, 0) > 0) {
      chosen = fd;
    } else {
      ::close(fd);
    }
  }
  if (n > 0 && !chosen) {
    return std::unexpected(
        Error{ErrorCode::kInvalidArgument,
              std::to_string(n) + " socket(s) passed by systemd, none a listening Unix stream socket"});
  }
  return chosen;
}

void notify_ready(std::string_view status) {
  sd_notifyf(0, "READY=1\nSTATUS=%.*s", static_cast<int>(status.size()), status.data());
}

void notify_reloading() {
  sd_notify(0, "RELOADING=1");
}

void notify_stopping() {
  sd_notify(0, "STOPPING=1");
}

void notify_status(std::string_view status) {
  sd_notifyf(0, "STATUS=%.*s", static_cast<int>(status.size()), status.data());
}

void notify_watchdog() {
  sd_notify(0, "WATCHDOG=1");
}

std::optional<std::chrono::milliseconds> watchdog_interval() {
  std::uint64_t usec = 0;
  if (sd_watchdog_enabled(0, &usec) <= 0 || usec == 0) return std::nullopt;
  // Ping at half the timeout so one late tick does not kill the daemon.
  return std::chrono::milliseconds(usec / 2000);
}

}  // namespace calib::service_manager
