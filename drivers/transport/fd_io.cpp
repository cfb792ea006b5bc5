// SPDX-License-Identifier: MIT
// Implements the fd plumbing shared by the fd-backed transports (see fd_io.hpp).
#include "fd_io.hpp"

#include <poll.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>

#include "calib/errno_text.hpp"

namespace calib::drivers::detail {

bool errno_means_gone(int err) noexcept {
  return err == EIO || err == ENODEV || err == ENXIO || err == EPIPE || err == ECONNRESET || err == EBADF ||
         err == ENOTCONN;
}

std::string errno_text(const char* what, int err) {
  return std::string(what) + ": " + calib::errno_message(err);
}

Result<std::size_t> fd_read(int fd, std::span<std::uint8_t> out, bool eof_is_gone, const std::string& name) {
  if (fd < 0) return fail(ErrorCode::kState, name + ": not open");
  for (;;) {
    const ssize_t n = ::read(fd, out.data(), out.size());
    if (n > 0) return static_cast<std::size_t>(n);
    if (n == 0) {
      if (eof_is_gone && !out.empty()) return fail(ErrorCode::kDeviceGone, name + ": end of stream");
      return std::size_t{0};
    }
    const int err = errno;
    if (err == EINTR) continue;
    if (err == EAGAIN || err == EWOULDBLOCK) return std::size_t{0};
    if (errno_means_gone(err)) return fail(ErrorCode::kDeviceGone, name + ": " + errno_text("read", err));
    return fail(ErrorCode::kIo, name + ": " + errno_text("read", err));
  }
}

Result<void> fd_write_all(int fd, std::span<const std::uint8_t> bytes, int timeout_ms, const std::string& name) {
  if (fd < 0) return fail(ErrorCode::kState, name + ": not open");
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
      continue;
    }
    const int err = n < 0 ? errno : EAGAIN;
    if (err == EINTR) continue;
    if (err != EAGAIN && err != EWOULDBLOCK) {
      if (errno_means_gone(err)) return fail(ErrorCode::kDeviceGone, name + ": " + errno_text("write", err));
      return fail(ErrorCode::kIo, name + ": " + errno_text("write", err));
    }
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
    if (left.count() <= 0) {
      return fail(ErrorCode::kTimeout, name + ": write deadline passed after " + std::to_string(done) + " of " +
                                           std::to_string(bytes.size()) + " bytes");
    }
    pollfd pfd{fd, POLLOUT, 0};
    const int r = ::poll(&pfd, 1, static_cast<int>(left.count()));
    if (r < 0 && errno != EINTR) return fail(ErrorCode::kIo, name + ": " + errno_text("poll", errno));
    if (r > 0 && (pfd.revents & (POLLERR | POLLNVAL)) != 0) {
      return fail(ErrorCode::kDeviceGone, name + ": poll reported an error on write");
    }
  }
  return {};
}

}  // namespace calib::drivers::detail
