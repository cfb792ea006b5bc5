// SPDX-License-Identifier: MIT
// Transport over an adopted, already-open fd (socketpair, pipe): used by tests and by
// callers that obtained the fd elsewhere. EOF means the peer is gone.
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <cerrno>

#include "calib/drivers/transport.hpp"
#include "fd_io.hpp"

namespace calib::drivers {
namespace {

class FdTransport final : public Transport {
 public:
  FdTransport(int fd, std::string name) : fd_(fd), name_(std::move(name)) {
    if (fd_ >= 0) {
      const int flags = ::fcntl(fd_, F_GETFL);
      if (flags >= 0) ::fcntl(fd_, F_SETFL, flags | O_NONBLOCK);
      ::fcntl(fd_, F_SETFD, FD_CLOEXEC);
    }
  }
  ~FdTransport() override { close(); }

  Result<void> open() override {
    if (fd_ < 0) return fail(ErrorCode::kState, name_ + ": an adopted fd cannot be re-opened");
    return {};
  }
  void close() noexcept override {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }
  bool is_open() const noexcept override { return fd_ >= 0; }
  Result<std::size_t> read(std::span<std::uint8_t> out) override {
    return detail::fd_read(fd_, out, /*eof_is_gone=*/true, name_);
  }
  Result<void> write(std::span<const std::uint8_t> bytes, int timeout_ms) override {
    return detail::fd_write_all(fd_, bytes, timeout_ms, name_);
  }
  Result<void> set_line_params(const LineParams&) override { return {}; }
  int native_handle() const noexcept override { return fd_; }
  std::string description() const override { return "fd:" + name_; }

 private:
  int fd_;
  std::string name_;
};

}  // namespace

std::unique_ptr<Transport> make_fd_transport(int fd, std::string name) {
  return std::make_unique<FdTransport>(fd, std::move(name));
}

Result<bool> wait_readable(const Transport& transport, int wake_fd, int timeout_ms) {
  const int fd = transport.native_handle();
  if (fd < 0) return fail(ErrorCode::kState, transport.description() + ": not open");
  pollfd fds[2] = {{fd, POLLIN, 0}, {wake_fd, POLLIN, 0}};
  const nfds_t n = wake_fd >= 0 ? 2 : 1;
  for (;;) {
    const int r = ::poll(fds, n, timeout_ms);
    if (r < 0) {
      if (errno == EINTR) continue;
      return fail(ErrorCode::kIo, detail::errno_text("poll", errno));
    }
    if (r == 0) return false;
    if ((fds[0].revents & POLLNVAL) != 0) {
      return fail(ErrorCode::kDeviceGone, transport.description() + ": fd no longer valid");
    }
    // POLLHUP/POLLERR: let read() drain what is left and then report the device gone.
    if ((fds[0].revents & (POLLIN | POLLHUP | POLLERR)) != 0) return true;
    return false;  // woken
  }
}

}  // namespace calib::drivers
