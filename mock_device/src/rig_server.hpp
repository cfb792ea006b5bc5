// SPDX-License-Identifier: MIT
// Rig control socket (protocol: proto/rig/README.md): newline-delimited JSON requests
// over a Unix stream socket, one JSON reply line per request.
//
// Survives: clients sending garbage, non-JSON, wrong types, huge lines (a line longer
// than 4 KiB is answered with an error and discarded), many clients, clients that
// disconnect mid-line or stop reading (dropped when their reply does not fit).
#pragma once

#include <filesystem>
#include <functional>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "rig.hpp"

namespace calib::mock {

// Handles one request line at time t_s; always returns a reply object.
nlohmann::json handle_rig_request(Rig& rig, double t_s, std::string_view line);

class RigServer {
 public:
  static Result<std::unique_ptr<RigServer>> listen(const std::filesystem::path& path);
  ~RigServer();
  RigServer(const RigServer&) = delete;
  RigServer& operator=(const RigServer&) = delete;

  // Descriptors to poll for input (listener first, then clients).
  std::vector<int> fds() const;
  // Accepts / reads / replies on every ready descriptor.
  void on_readable(int fd, Rig& rig, double t_s);

 private:
  RigServer() = default;
  struct Client {
    int fd = -1;
    std::string buf;
    bool overflow = false;
  };
  void accept_clients();
  void serve(Client& c, Rig& rig, double t_s);

  int listen_fd_ = -1;
  std::filesystem::path path_;
  std::vector<Client> clients_;
};

}  // namespace calib::mock
