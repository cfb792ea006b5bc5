// SPDX-License-Identifier: MIT
// Pseudo-terminal endpoint (see pty_endpoint.hpp).
#include "pty_endpoint.hpp"

#include <fcntl.h>
#include <stdlib.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include "calib/errno_text.hpp"

namespace calib::mock {

Result<std::unique_ptr<PtyEndpoint>> PtyEndpoint::create(const std::filesystem::path& link) {
  std::unique_ptr<PtyEndpoint> p(new PtyEndpoint());
  p->master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (p->master_ < 0) return fail(ErrorCode::kIo, std::string("posix_openpt: ") + calib::errno_message(errno));
  if (::grantpt(p->master_) != 0 || ::unlockpt(p->master_) != 0) {
    return fail(ErrorCode::kIo, std::string("grantpt/unlockpt: ") + calib::errno_message(errno));
  }
  char name[128];
  if (::ptsname_r(p->master_, name, sizeof name) != 0) {
    return fail(ErrorCode::kIo, std::string("ptsname: ") + calib::errno_message(errno));
  }
  p->slave_path_ = name;
  p->slave_keepalive_ = ::open(name, O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (p->slave_keepalive_ < 0)
    return fail(ErrorCode::kIo, "open " + p->slave_path_ + ": " + calib::errno_message(errno));
  termios tio{};
  if (::tcgetattr(p->slave_keepalive_, &tio) != 0) return fail(ErrorCode::kIo, "tcgetattr");
  ::cfmakeraw(&tio);
  ::cfsetispeed(&tio, B921600);
  ::cfsetospeed(&tio, B921600);
  if (::tcsetattr(p->slave_keepalive_, TCSANOW, &tio) != 0) return fail(ErrorCode::kIo, "tcsetattr");
  if (!link.empty()) {
    // Publish atomically: a symlink under a temporary name, renamed over PATH.
    std::error_code ec;
    const std::filesystem::path tmp = link.string() + ".tmp" + std::to_string(::getpid());
    std::filesystem::remove(tmp, ec);
    std::filesystem::create_symlink(p->slave_path_, tmp, ec);
    if (ec) return fail(ErrorCode::kIo, "symlink " + tmp.string() + ": " + ec.message());
    std::filesystem::rename(tmp, link, ec);
    if (ec) return fail(ErrorCode::kIo, "rename to " + link.string() + ": " + ec.message());
    p->link_ = link;
  }
  return p;
}

PtyEndpoint::~PtyEndpoint() {
  if (!link_.empty()) {
    std::error_code ec;
    // Only remove the link if it still points at our slave (a newer mock may own PATH).
    if (std::filesystem::read_symlink(link_, ec) == slave_path_) std::filesystem::remove(link_, ec);
  }
  if (slave_keepalive_ >= 0) ::close(slave_keepalive_);
  if (master_ >= 0) ::close(master_);
}

std::size_t PtyEndpoint::read_some(std::span<std::uint8_t> buf) noexcept {
  const ssize_t n = ::read(master_, buf.data(), buf.size());
  return n > 0 ? static_cast<std::size_t>(n) : 0;
}

std::size_t PtyEndpoint::write_some(std::span<const std::uint8_t> bytes) noexcept {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(master_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else if (n < 0 && errno == EINTR) {
      continue;
    } else {
      break;  // EAGAIN (host not reading) or error: the caller keeps or drops the rest
    }
  }
  return done;
}

}  // namespace calib::mock
