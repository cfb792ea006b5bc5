// SPDX-License-Identifier: MIT
// Blocking varlink client over a Unix stream socket: NUL framing with a size bound and
// poll()-based deadlines. Survives partial reads/writes and EINTR; reports EOF, timeouts,
// oversize and malformed replies as errors instead of hanging or throwing.
#include "calib/client/varlink_client.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <utility>

#include "calib/errno_text.hpp"
#include "calib/socket_path.hpp"

namespace calib::calibctl {
namespace {

std::string errno_text(const std::string& what) {
  return what + ": " + calib::errno_message(errno);
}

}  // namespace

std::string default_socket_path() {
  return client_default_socket_path();
}

Result<VarlinkClient> VarlinkClient::connect(const std::string& socket_path) {
  sockaddr_un addr{};
  if (socket_path.empty() || socket_path.size() >= sizeof addr.sun_path) {
    return fail(ErrorCode::kInvalidArgument, "bad socket path: " + socket_path);
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::kIo, errno_text("socket"));
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, socket_path.c_str(), socket_path.size() + 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    auto err = fail(errno == ENOENT || errno == ECONNREFUSED ? ErrorCode::kNotFound : ErrorCode::kIo,
                    errno_text("connect " + socket_path));
    ::close(fd);
    return err;
  }
  return VarlinkClient(fd);
}

VarlinkClient::VarlinkClient(VarlinkClient&& other) noexcept
    : fd_(std::exchange(other.fd_, -1)), in_(std::move(other.in_)) {}

VarlinkClient& VarlinkClient::operator=(VarlinkClient&& other) noexcept {
  if (this != &other) {
    if (fd_ >= 0) ::close(fd_);
    fd_ = std::exchange(other.fd_, -1);
    in_ = std::move(other.in_);
  }
  return *this;
}

VarlinkClient::~VarlinkClient() {
  if (fd_ >= 0) ::close(fd_);
}

Result<void> VarlinkClient::send(const std::string& method, const nlohmann::json& parameters, bool more, bool oneway) {
  nlohmann::json msg{{"method", method}};
  if (!parameters.is_null()) msg["parameters"] = parameters;
  if (more) msg["more"] = true;
  if (oneway) msg["oneway"] = true;
  std::string bytes = msg.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  bytes.push_back('\0');
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(ErrorCode::kIo, errno_text("send"));
    }
    off += static_cast<std::size_t>(n);
  }
  return {};
}

Result<VarlinkMessage> VarlinkClient::receive(int timeout_ms) {
  using Clock = std::chrono::steady_clock;
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms < 0 ? 0 : timeout_ms);
  std::array<char, 65536> buf{};
  for (;;) {
    if (const auto nul = in_.find('\0'); nul != std::string::npos) {
      std::string text = in_.substr(0, nul);
      in_.erase(0, nul + 1);
      auto json = nlohmann::json::parse(text, nullptr, false);
      if (json.is_discarded() || !json.is_object()) {
        return fail(ErrorCode::kProtocol, "daemon sent a malformed message");
      }
      VarlinkMessage msg;
      if (auto p = json.find("parameters"); p != json.end() && p->is_object()) {
        msg.parameters = std::move(*p);
      }
      if (auto e = json.find("error"); e != json.end() && e->is_string()) msg.error = *e;
      if (auto c = json.find("continues"); c != json.end() && c->is_boolean()) msg.continues = *c;
      return msg;
    }
    if (in_.size() > kMaxMessageBytes) return fail(ErrorCode::kProtocol, "reply too large");
    int wait_ms = -1;
    if (timeout_ms >= 0) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now());
      if (left.count() <= 0) return fail(ErrorCode::kTimeout, "no reply from calibd in time");
      wait_ms = static_cast<int>(left.count());
    }
    pollfd pfd{fd_, POLLIN, 0};
    const int rc = ::poll(&pfd, 1, wait_ms);
    if (rc < 0) {
      if (errno == EINTR) continue;
      return fail(ErrorCode::kIo, errno_text("poll"));
    }
    if (rc == 0) continue;  // the deadline check above reports the timeout
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
    if (n == 0) return fail(ErrorCode::kIo, "calibd closed the connection");
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return fail(ErrorCode::kIo, errno_text("recv"));
    }
    in_.append(buf.data(), static_cast<std::size_t>(n));
  }
}

Result<VarlinkMessage> VarlinkClient::call(const std::string& method, const nlohmann::json& parameters,
                                           int timeout_ms) {
  if (auto sent = send(method, parameters); !sent) return std::unexpected(sent.error());
  return receive(timeout_ms);
}

}  // namespace calib::calibctl
