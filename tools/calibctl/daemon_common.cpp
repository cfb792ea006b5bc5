// SPDX-License-Identifier: MIT
// calibctl ↔ calibd plumbing shared by the daemon commands: connect, call, and readable
// messages for the typed errors of proto/control/io.calibd.varlink.
#include "daemon_common.hpp"

#include <cstdio>

namespace calib::calibctl {

std::optional<VarlinkClient> connect_daemon(const std::string& socket) {
  const std::string path = socket.empty() ? default_socket_path() : socket;
  auto client = VarlinkClient::connect(path);
  if (!client) {
    std::fprintf(stderr, "calibctl: cannot reach calibd at %s: %s\n", path.c_str(), client.error().message.c_str());
    return std::nullopt;
  }
  return std::move(*client);
}

std::optional<nlohmann::json> call_daemon(VarlinkClient& client, const std::string& method,
                                          const nlohmann::json& parameters, int timeout_ms) {
  auto reply = client.call(method, parameters, timeout_ms);
  if (!reply) {
    std::fprintf(stderr, "calibctl: %s: %s\n", method.c_str(), reply.error().message.c_str());
    return std::nullopt;
  }
  if (!reply->error.empty()) {
    std::fprintf(stderr, "calibctl: %s\n", describe_error(reply->error, reply->parameters).c_str());
    return std::nullopt;
  }
  return std::move(reply->parameters);
}

std::string describe_error(const std::string& fq_error, const nlohmann::json& p) {
  auto s = [&p](const char* key) {
    auto it = p.find(key);
    if (it == p.end() || it->is_null()) return std::string("?");
    return it->is_string() ? it->get<std::string>() : it->dump();
  };
  if (fq_error == "io.calibd.DeviceNotFound") return "no such device: " + s("id");
  if (fq_error == "io.calibd.SessionNotFound") return "no such session: " + s("session");
  if (fq_error == "io.calibd.InvalidParameter") return "invalid " + s("parameter") + ": " + s("reason");
  // The daemon's own sentence, when it sends one (it names the groups it is configured with).
  const auto reason = p.find("reason");
  const bool has_reason = reason != p.end() && reason->is_string() && !reason->get<std::string>().empty();
  if (fq_error == "io.calibd.PermissionDenied") {
    if (has_reason) return "permission denied: " + s("reason");
    if (p.contains("owner_uid") && !p["owner_uid"].is_null()) {
      return "permission denied: " + s("method") + ": the session belongs to uid " + s("owner_uid") +
             "; only its owner or an admin may control it (your uid " + s("uid") + ")";
    }
    return "permission denied: " + s("method") + " needs admin rights (your uid " + s("uid") + ")";
  }
  if (fq_error == "io.calibd.DeviceBusy") {
    return has_reason ? "device busy: " + s("reason") : "device " + s("id") + " is busy (session " + s("session") + ")";
  }
  if (fq_error == "io.calibd.DeviceGone") return "device " + s("id") + " is unplugged";
  if (fq_error == "io.calibd.Unsupported") return "device " + s("id") + " cannot do this: " + s("reason");
  if (fq_error == "io.calibd.InsufficientPlan") {
    return "plan " + s("plan") + " has " + s("poses") + " poses, but model " + s("model") + " with method " +
           s("method") + " needs at least " + s("minimum_poses") + "; choose a plan with more poses (--plan 12) or " +
           "a model with fewer parameters (--model m6)";
  }
  if (fq_error == "io.calibd.SolveFailed") return "solving " + s("device") + " failed: " + s("reason");
  if (fq_error == "io.calibd.Timeout") return "device " + s("id") + " did not answer in time (" + s("step") + ")";
  if (fq_error == "io.calibd.TooManyRequests") {
    return "calibd refused the request: uid " + s("uid") + " already has " + s("limit") +
           " device requests waiting; retry once some are answered";
  }
  if (fq_error == "io.calibd.MessageTooLarge")
    return "request too large for calibd (at most " + s("max_bytes") + " bytes)";
  if (fq_error == "io.calibd.ProtocolError") return "calibd refused the request: " + s("reason");
  if (fq_error == "io.calibd.InternalError") return "calibd internal error: " + s("message");
  // What the device runs after a failed write (null: no calibration); older daemons omit it.
  auto kept = [&p]() -> std::string {
    auto it = p.find("generation_kept");
    if (it == p.end()) return "";
    return "; the device keeps " + (it->is_null() ? std::string("no calibration") : "generation " + it->dump());
  };
  if (fq_error == "io.calibd.WriteFailed") {
    return "flash write to " + s("device") + " failed at " + s("step") + ": " + s("reason") + kept();
  }
  if (fq_error == "io.calibd.VerifyFailed") {
    return "verification of " + s("device") + " failed: ‖a‖ − g = " + s("norm_error_mps2") +
           " m/s² exceeds the tolerance ±" + s("tolerance_mps2") + " m/s²" + kept();
  }
  if (fq_error == "io.calibd.WrongState") return "session " + s("session") + " is " + s("state") + ": " + s("reason");
  if (fq_error == "org.varlink.service.MethodNotFound") return "calibd does not implement " + s("method");
  if (fq_error == "org.varlink.service.InvalidParameter") return "invalid parameter: " + s("parameter");
  return fq_error + " " + p.dump();
}

}  // namespace calib::calibctl
