// SPDX-License-Identifier: MIT
// A small blocking varlink client (calibctl, tests, anything that talks to calibd):
// connect to a Unix socket, send NUL-terminated JSON calls, read replies with deadlines.
//
// API note
//   auto client = VarlinkClient::connect("/run/calibd/calibd.sock");
//   auto reply = client->call("io.calibd.ListDevices", {});      // Result<VarlinkMessage>
//   if (reply && reply->error.empty()) use(reply->parameters);
//   client->send("io.calibd.Subscribe", {{"session", id}}, /*more=*/true);
//   while (auto m = client->receive(timeout_ms)) { ...; if (!m->continues) break; }
// Transport failures (connect, EOF, timeout, oversize, bad JSON) are Result errors; a
// varlink error reply is a successful VarlinkMessage with `error` set.
#pragma once

#include <cstddef>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/result.hpp"

namespace calib::calibctl {

struct VarlinkMessage {
  nlohmann::json parameters = nlohmann::json::object();
  std::string error;  // fully qualified error name; empty for a reply
  bool continues = false;
};

class VarlinkClient {
 public:
  static constexpr std::size_t kMaxMessageBytes = 16u << 20;

  static Result<VarlinkClient> connect(const std::string& socket_path);
  VarlinkClient(VarlinkClient&& other) noexcept;
  VarlinkClient& operator=(VarlinkClient&& other) noexcept;
  VarlinkClient(const VarlinkClient&) = delete;
  VarlinkClient& operator=(const VarlinkClient&) = delete;
  ~VarlinkClient();

  Result<void> send(const std::string& method, const nlohmann::json& parameters, bool more = false,
                    bool oneway = false);
  // Next message; timeout_ms < 0 waits forever.
  Result<VarlinkMessage> receive(int timeout_ms = -1);
  // send + receive of a plain call.
  Result<VarlinkMessage> call(const std::string& method, const nlohmann::json& parameters, int timeout_ms = 30000);
  int fd() const noexcept { return fd_; }

 private:
  explicit VarlinkClient(int fd) : fd_(fd) {}
  int fd_ = -1;
  std::string in_;
};

// The socket calibctl uses without --socket: the shared rule of calib/socket_path.hpp (the
// socket calibd of this user binds by default, else the system daemon's).
std::string default_socket_path();

}  // namespace calib::calibctl
