// SPDX-License-Identifier: MIT
// Serial transport over termios. Problem: a tty comes up in cooked mode with echo, line
// editing and whatever baud the last user left; the wire protocol needs a raw, 8N1,
// non-blocking byte pipe with low latency. Failures survived: the path is a symlink to a
// pty (tests, mock device), the port vanishes (EIO/ENODEV, hang-up with a 0-byte read),
// the driver does not support ASYNC_LOW_LATENCY (ptys) or has no FTDI latency_timer
// (ignored), an unsupported baud (error value), a port another program holds (kBusy,
// "port already in use"): the port is opened exclusively with an advisory flock(LOCK_EX) on
// the device node (which also holds against root, unlike TIOCEXCL) plus TIOCEXCL (which also
// stops programs that do not flock, e.g. a serial monitor, unless they are root); close()
// clears TIOCEXCL before closing so the next user is not locked out.
#include <fcntl.h>
#include <linux/serial.h>
#include <poll.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <climits>
#include <cstdlib>
#include <fstream>
#include <string>

#include "calib/drivers/transport.hpp"
#include "fd_io.hpp"

namespace calib::drivers {
namespace {

Result<speed_t> baud_constant(std::uint32_t baud) {
  switch (baud) {
    case 9600:
      return B9600;
    case 19200:
      return B19200;
    case 38400:
      return B38400;
    case 57600:
      return B57600;
    case 115200:
      return B115200;
    case 230400:
      return B230400;
    case 460800:
      return B460800;
    case 500000:
      return B500000;
    case 921600:
      return B921600;
    case 1000000:
      return B1000000;
    case 2000000:
      return B2000000;
    case 3000000:
      return B3000000;
    case 4000000:
      return B4000000;
    default:
      return fail(ErrorCode::kInvalidArgument, "unsupported baud " + std::to_string(baud));
  }
}

// FTDI USB-serial adapters buffer up to 16 ms by default; 1 ms keeps sample latency low.
// Absent on everything but usb-serial devices: silently skipped.
void set_ftdi_latency_timer(const std::string& path) {
  char resolved[PATH_MAX];
  if (::realpath(path.c_str(), resolved) == nullptr) return;
  std::string name(resolved);
  name = name.substr(name.find_last_of('/') + 1);
  std::ofstream timer("/sys/bus/usb-serial/devices/" + name + "/latency_timer");
  if (timer) timer << "1\n";
}

class SerialTransport final : public Transport {
 public:
  SerialTransport(std::string path, LineParams params)
      : path_(std::move(path)), params_(params), name_("serial:" + path_) {}
  ~SerialTransport() override { close(); }

  Result<void> open() override {
    if (fd_ >= 0) return {};
    const int fd = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      const int err = errno;
      if (err == EBUSY)
        return fail(ErrorCode::kBusy, name_ + ": port already in use (opened exclusively by another program)");
      const ErrorCode code = err == ENOENT                     ? ErrorCode::kNotFound
                             : (err == EACCES || err == EPERM) ? ErrorCode::kPermission
                                                               : ErrorCode::kIo;
      return fail(code, name_ + ": " + detail::errno_text("open", err));
    }
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      const int err = errno;
      ::close(fd);
      if (err == EWOULDBLOCK)
        return fail(ErrorCode::kBusy, name_ + ": port already in use (locked by another program)");
      return fail(ErrorCode::kIo, name_ + ": " + detail::errno_text("flock", err));
    }
    ::ioctl(fd, TIOCEXCL);  // best effort: some ttys refuse it, the flock still holds
    fd_ = fd;
    if (auto r = apply(params_); !r) {
      close();
      return r;
    }
    return {};
  }

  void close() noexcept override {
    if (fd_ >= 0) {
      ::ioctl(fd_, TIOCNXCL);
      ::close(fd_);  // releases the flock
    }
    fd_ = -1;
  }
  bool is_open() const noexcept override { return fd_ >= 0; }

  Result<std::size_t> read(std::span<std::uint8_t> out) override {
    auto n = detail::fd_read(fd_, out, /*eof_is_gone=*/false, name_);
    if (n && *n == 0 && !out.empty() && hung_up()) {
      return fail(ErrorCode::kDeviceGone, name_ + ": hang-up");
    }
    return n;
  }

  Result<void> write(std::span<const std::uint8_t> bytes, int timeout_ms) override {
    return detail::fd_write_all(fd_, bytes, timeout_ms, name_);
  }

  Result<void> set_line_params(const LineParams& params) override {
    params_ = params;
    if (fd_ < 0) return {};
    return apply(params);
  }

  int native_handle() const noexcept override { return fd_; }
  std::string description() const override { return name_; }

 private:
  bool hung_up() const noexcept {
    pollfd pfd{fd_, POLLIN, 0};
    return ::poll(&pfd, 1, 0) > 0 && (pfd.revents & (POLLHUP | POLLERR | POLLNVAL)) != 0;
  }

  Result<void> apply(const LineParams& params) {
    auto speed = baud_constant(params.baud);
    if (!speed) return std::unexpected(speed.error());
    termios tio{};
    if (::tcgetattr(fd_, &tio) != 0) {
      return fail(errno == ENOTTY ? ErrorCode::kInvalidArgument : ErrorCode::kIo,
                  name_ + ": " + detail::errno_text("tcgetattr", errno));
    }
    ::cfmakeraw(&tio);
    tio.c_cflag &= ~static_cast<tcflag_t>(CSIZE | PARENB | CSTOPB | CRTSCTS);
    tio.c_cflag |= CS8 | CLOCAL | CREAD;
    if (params.rtscts) tio.c_cflag |= CRTSCTS;
    tio.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
    tio.c_cc[VMIN] = 0;
    tio.c_cc[VTIME] = 0;
    ::cfsetispeed(&tio, *speed);
    ::cfsetospeed(&tio, *speed);
    if (::tcsetattr(fd_, TCSANOW, &tio) != 0) {
      return fail(ErrorCode::kIo, name_ + ": " + detail::errno_text("tcsetattr", errno));
    }
    if (params.low_latency) {
      serial_struct ss{};
      if (::ioctl(fd_, TIOCGSERIAL, &ss) == 0) {  // ptys do not support it: ignored
        ss.flags |= ASYNC_LOW_LATENCY;
        ::ioctl(fd_, TIOCSSERIAL, &ss);
      }
      set_ftdi_latency_timer(path_);
    }
    return {};
  }

  std::string path_;
  LineParams params_;
  std::string name_;
  int fd_ = -1;
};

}  // namespace

std::unique_ptr<Transport> make_serial_transport(std::string path, LineParams params) {
  return std::make_unique<SerialTransport>(std::move(path), params);
}

}  // namespace calib::drivers
