// SPDX-License-Identifier: MIT
// Following a running session from calibctl (calibrate after StartSession, attach): the
// event stream with the human presentation or quiet JSON, an optional rig driven by the
// prompts, the operator's signals, and the final outcome (table, or one JSON object).
//
// Signals (docs/calibctl.md "Signals"): SIGINT, SIGTERM and SIGHUP end the follow with
// status 128 + signal (130, 143, 129). When this process owns the session and it is not
// detached (calibrate without --detach), the signal first aborts the session and waits up to
// kAbortWaitS for its end, so the outcome can still be printed; a second signal leaves at
// once (the daemon then aborts the session itself: its owner's connection closes). A
// detached session (calibrate --detach) or one only attached to is left running.
#pragma once

#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calib/client/varlink_client.hpp"
#include "daemon_rig.hpp"

namespace calib::calibctl {

inline constexpr double kAbortWaitS = 10.0;

// Drives the rig: one move per new target, re-sent after retries that mean "not there".
class RigDriver {
 public:
  RigDriver(RigClient rig, double speed_dps) : rig_(std::move(rig)), speed_dps_(speed_dps) {}
  // Learns where the rig is, so the first move is timed by its real angle (and skipped
  // when the fixture is already in the first requested pose).
  Result<void> query_position();
  Result<void> on_event(const nlohmann::json& event);
  double move_total_s() const { return move_total_s_; }
  double commanded_total_s() const { return commanded_total_s_; }
  int moves() const { return moves_; }

 private:
  Result<void> move();

  RigClient rig_;
  double speed_dps_;
  std::array<double, 3> target_{0, 0, 1};
  std::array<double, 3> current_{0, 0, 1};
  bool have_target_ = false;
  double move_total_s_ = 0.0;
  double commanded_total_s_ = 0.0;
  int moves_ = 0;
};

// "unix:PATH" → a connected driver that knows the rig's position; prints the reason and
// returns the exit status on failure.
struct RigSetup {
  std::optional<RigDriver> rig;
  int exit_code = 0;  // kExitOk when usable (or no rig asked)
};
RigSetup connect_rig(const std::string& spec, double speed_dps);

struct FollowOptions {
  std::string session;
  bool json = false;
  bool owner = false;  // this process started the session: a signal aborts it unless detached
  bool detached = false;
  RigDriver* rig = nullptr;
  // attach: the first event that carries a prompt moves the rig there (the prompt event
  // itself may be long past)
  bool rig_follows_first_prompt = false;
  std::string header;  // printed (human mode) before the first event
};

// Follows until the session's `finished` event, then fetches and prints the outcome.
// Exit status: 0 when done and every device accepted without error, 1 otherwise, 128 + n
// after signal n.
int follow_session(VarlinkClient& commands, VarlinkClient& events, const FollowOptions& options);

// GetResult, then the result table (or one JSON object {session, state, wall_s, devices,
// abort_reason, rig_*}); the exit status as for follow_session without signals.
int print_session_outcome(VarlinkClient& client, const std::string& session, bool json, double local_wall_s,
                          const RigDriver* rig);

// Installs the SIGINT / SIGTERM / SIGHUP handlers follow_session reacts to.
void install_follow_signals();

}  // namespace calib::calibctl
