// SPDX-License-Identifier: MIT
// Rig (positioner) client: newline-delimited JSON request/reply over a Unix socket with
// deadlines. Survives partial reads and EINTR; a rig that hangs up, stalls or answers
// {"ok": false} is reported as an error, never waited on forever.
#include "daemon_rig.hpp"

#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <thread>
#include <utility>

#include "calib/errno_text.hpp"

namespace calib::calibctl {
namespace {

using Clock = std::chrono::steady_clock;
constexpr std::size_t kMaxLineBytes = 1u << 20;

}  // namespace

double rig_move_duration_s(double angle_deg, double speed_dps, double min_s) {
  if (speed_dps <= 0) return min_s;
  return std::max(min_s, angle_deg / speed_dps);
}

Result<RigClient> RigClient::connect(const std::string& socket_path) {
  sockaddr_un addr{};
  if (socket_path.empty() || socket_path.size() >= sizeof addr.sun_path) {
    return fail(ErrorCode::kInvalidArgument, "bad rig socket path: " + socket_path);
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::kIo, std::string("socket: ") + calib::errno_message(errno));
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, socket_path.c_str(), socket_path.size() + 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    auto err = fail(ErrorCode::kNotFound, "connect rig " + socket_path + ": " + calib::errno_message(errno));
    ::close(fd);
    return err;
  }
  return RigClient(fd);
}

RigClient::RigClient(RigClient&& other) noexcept : fd_(std::exchange(other.fd_, -1)), in_(std::move(other.in_)) {}

RigClient::~RigClient() {
  if (fd_ >= 0) ::close(fd_);
}

Result<nlohmann::json> RigClient::request(const nlohmann::json& command, int timeout_ms) {
  std::string line = command.dump() + "\n";
  std::size_t off = 0;
  while (off < line.size()) {
    const ssize_t n = ::send(fd_, line.data() + off, line.size() - off, MSG_NOSIGNAL);
    if (n < 0) {
      if (errno == EINTR) continue;
      return fail(ErrorCode::kIo, std::string("rig send: ") + calib::errno_message(errno));
    }
    off += static_cast<std::size_t>(n);
  }
  const auto deadline = Clock::now() + std::chrono::milliseconds(timeout_ms);
  char buf[4096];
  for (;;) {
    if (auto nl = in_.find('\n'); nl != std::string::npos) {
      std::string text = in_.substr(0, nl);
      in_.erase(0, nl + 1);
      auto reply = nlohmann::json::parse(text, nullptr, false);
      if (reply.is_discarded() || !reply.is_object())
        return fail(ErrorCode::kProtocol, "rig sent malformed reply: " + text);
      if (!reply.value("ok", false)) {
        return fail(ErrorCode::kNak, "rig refused " + command.value("cmd", std::string("?")) + ": " +
                                         (reply.contains("error") ? reply["error"].dump() : text));
      }
      return reply;
    }
    if (in_.size() > kMaxLineBytes) return fail(ErrorCode::kProtocol, "rig reply too long");
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return fail(ErrorCode::kTimeout, "rig did not answer in time");
    pollfd pfd{fd_, POLLIN, 0};
    const int rc = ::poll(&pfd, 1, static_cast<int>(left));
    if (rc < 0 && errno != EINTR) return fail(ErrorCode::kIo, std::string("rig poll: ") + calib::errno_message(errno));
    if (rc <= 0) continue;
    const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
    if (n == 0) return fail(ErrorCode::kIo, "rig closed the connection");
    if (n < 0) {
      if (errno == EINTR || errno == EAGAIN) continue;
      return fail(ErrorCode::kIo, std::string("rig recv: ") + calib::errno_message(errno));
    }
    in_.append(buf, static_cast<std::size_t>(n));
  }
}

Result<double> RigClient::move_and_settle(const std::array<double, 3>& gravity_up, double duration_s, int poll_ms,
                                          int timeout_ms) {
  const auto t0 = Clock::now();
  auto moved = request({{"cmd", "move"}, {"gravity", gravity_up}, {"duration_s", duration_s}});
  if (!moved) return std::unexpected(moved.error());
  const auto deadline = t0 + std::chrono::milliseconds(timeout_ms);
  for (;;) {
    auto status = request({{"cmd", "status"}});
    if (!status) return std::unexpected(status.error());
    if (status->value("settled", false)) {
      return std::chrono::duration<double>(Clock::now() - t0).count();
    }
    if (Clock::now() > deadline) return fail(ErrorCode::kTimeout, "rig did not settle in time");
    std::this_thread::sleep_for(std::chrono::milliseconds(poll_ms));
  }
}

}  // namespace calib::calibctl
