// SPDX-License-Identifier: MIT
// calibctl as an automated rig driver: a client of the rig (positioner) protocol of
// proto/rig/README.md — newline-delimited JSON over a Unix socket:
//   {"cmd":"move","gravity":[x,y,z],"duration_s":d}  → {"ok":true,...}
//   {"cmd":"status"}                                 → {"ok":true,"settled":bool,...}
// `gravity` is the wanted "up" direction in the device frame, as in the daemon's prompts.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/result.hpp"

namespace calib::calibctl {

class RigClient {
 public:
  static Result<RigClient> connect(const std::string& socket_path);
  RigClient(RigClient&& other) noexcept;
  RigClient& operator=(RigClient&&) = delete;
  RigClient(const RigClient&) = delete;
  ~RigClient();

  // One request line, one reply line; a reply without "ok": true is an error.
  Result<nlohmann::json> request(const nlohmann::json& command, int timeout_ms = 5000);
  // Commands the move, then polls status every poll_ms until settled (or timeout).
  // Returns the seconds from the move command until settled.
  Result<double> move_and_settle(const std::array<double, 3>& gravity_up, double duration_s, int poll_ms = 20,
                                 int timeout_ms = 60000);

 private:
  explicit RigClient(int fd) : fd_(fd) {}
  int fd_ = -1;
  std::string in_;
};

// Move time for a rotation by angle_deg at speed_dps, never below min_s.
double rig_move_duration_s(double angle_deg, double speed_dps, double min_s);

}  // namespace calib::calibctl
