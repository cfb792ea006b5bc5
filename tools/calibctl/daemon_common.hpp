// SPDX-License-Identifier: MIT
// Shared pieces of calibctl's daemon commands: connecting to calibd, turning a varlink
// error reply into a message, and the arguments of the long-running commands
// (calibrate, watch) that live in their own files.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/client/varlink_client.hpp"
#include "calib/result.hpp"

namespace calib::calibctl {

// Exit codes of every command.
inline constexpr int kExitOk = 0;
inline constexpr int kExitFailed = 1;
inline constexpr int kExitUsage = 2;

// Connects to `socket` (empty: default_socket_path()); prints the reason on failure.
std::optional<VarlinkClient> connect_daemon(const std::string& socket);

// Calls `method`; on transport failure or a varlink error prints "calibctl: ..." to
// stderr and returns nullopt, else the reply parameters.
std::optional<nlohmann::json> call_daemon(VarlinkClient& client, const std::string& method,
                                          const nlohmann::json& parameters, int timeout_ms = 60000);

// "io.calibd.DeviceNotFound {"id":"x"}" → "device not found: x" (known errors), or the
// raw name and parameters.
std::string describe_error(const std::string& fq_error, const nlohmann::json& parameters);

struct CalibrateArgs {
  std::string socket;
  std::vector<std::string> devices;
  std::string plan = "12";
  std::string model;
  std::string method;
  std::optional<double> g_mps2;
  std::optional<double> latitude_deg;  // g from WGS-84 normal gravity instead of --g
  std::optional<double> height_m;
  std::optional<double> tolerance_mg;
  std::optional<double> collect_s;
  std::optional<double> idle_timeout_s;
  std::optional<double> pose_tolerance_deg;
  bool write = false;
  bool yes = false;
  bool no_verify = false;
  std::string rig;              // "unix:PATH" or empty
  double rig_speed_dps = 90.0;  // rig rotation speed used to choose move durations
  bool json = false;
  bool detach = false;  // the session survives this process (StartSession detach: true)
};
int run_calibrate(const CalibrateArgs& args);

struct AttachArgs {
  std::string socket;
  std::string session;
  std::string rig;
  double rig_speed_dps = 90.0;
  bool json = false;
};
// Follows a running (e.g. detached) session like calibrate does, without owning it.
int run_attach(const AttachArgs& args);

// Follows a session's events (newest running session when `session` is empty); human mode
// ends with the result table.
int run_watch(const std::string& socket, const std::string& session, bool json);

}  // namespace calib::calibctl
