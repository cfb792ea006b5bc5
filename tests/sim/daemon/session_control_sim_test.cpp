// SPDX-License-Identifier: MIT
// Session ownership and control through the real binaries (issue 12, Deliver 1 and 2): a
// session dies with the connection that started it unless detached, also across a daemon
// restart; a stalled session ends at its idle timeout; calibctl's signals; calibctl's
// sessions / skip / redo / confirm / attach / abort commands.
#include <gtest/gtest.h>

#include <fstream>

#include "session_control_harness.hpp"

using namespace calib::simtest;

namespace {

// Reads the Subscribe stream of `session` until its finished event; the events seen.
std::vector<json> follow_to_end(const TempDir& dir, const std::string& session, double timeout_s) {
  std::vector<json> seen;
  Varlink events(dir / "calibd.sock");
  if (!events.send("io.calibd.Subscribe", {{"session", session}}, true)) return seen;
  const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
  while (Clock::now() < deadline) {
    auto msg = events.receive(0.5);
    if (!msg || !msg->contains("parameters")) continue;
    seen.push_back((*msg)["parameters"]["event"]);
    if (seen.back()["type"] == "finished") break;
  }
  return seen;
}

json start_session(Varlink& ctl, const std::string& serial, json extra = json::object()) {
  json params = {{"devices", {serial}}, {"plan", "12"}, {"model", "m9"}, {"collect_s", 0.5}};
  params.update(extra);
  return ctl.call("io.calibd.StartSession", params);
}

}  // namespace

TEST(SessionOwnership, ClientDisconnectAbortsItsSessionAndTheStoreKeepsTheReason) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  std::string id;
  {
    Varlink owner(dir / "calibd.sock");
    auto started = start_session(owner, serials[0]);
    ASSERT_TRUE(started.contains("parameters")) << started.dump();
    id = started["parameters"]["session"];
    EXPECT_EQ(device_entry(dir)["state"], "in_session");
  }  // the owner's connection closes here
  const auto seen = follow_to_end(dir, id, 10);
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back()["type"], "finished") << seen.back().dump();
  EXPECT_EQ(seen.back()["state"], "aborted");
  EXPECT_EQ(seen.back().value("abort_reason", ""), "client_disconnected");
  EXPECT_TRUE(wait_for([&] { return device_entry(dir)["state"] == "streaming"; }, 5)) << device_entry(dir).dump();

  // The store has the reason: after a restart GetResult and ListSessions still say it.
  calibd->kill(SIGTERM);
  calibd = start_calibd_with(dir, {}, "calibd2.log");
  Varlink v(dir / "calibd.sock");
  auto result = v.call("io.calibd.GetResult", {{"session", id}});
  ASSERT_TRUE(result.contains("parameters")) << result.dump();
  EXPECT_EQ(result["parameters"]["state"], "aborted");
  EXPECT_EQ(result["parameters"]["abort_reason"], "client_disconnected");
  const json& d = result["parameters"]["devices"][0];
  EXPECT_FALSE(d["written"].get<bool>());
  EXPECT_EQ(d["error"], "aborted: client_disconnected");
  EXPECT_EQ(session_summary(dir, id)["abort_reason"], "client_disconnected");
}

TEST(SessionOwnership, SessionNotDetachedIsAbortedNotPausedAfterADaemonRestart) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U);
  Varlink owner(dir / "calibd.sock");
  auto started = start_session(owner, serials[0]);
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  const std::string id = started["parameters"]["session"];
  calibd->kill(SIGKILL);  // nothing gets the chance to end the session cleanly
  calibd = start_calibd_with(dir, {}, "calibd2.log");
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U);
  const json s = session_summary(dir, id);
  EXPECT_EQ(s["state"], "aborted") << s.dump() << calibd->output();
  EXPECT_EQ(s["abort_reason"], "client_disconnected");
  EXPECT_TRUE(wait_for([&] { return device_entry(dir)["state"] == "streaming"; }, 10)) << device_entry(dir).dump();
  // The device is free for a new session.
  Varlink again(dir / "calibd.sock");
  EXPECT_TRUE(start_session(again, serials[0]).contains("parameters"));
}

TEST(SessionOwnership, DetachedSessionSurvivesItsClientAndADaemonRestart) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U);
  std::string id;
  {
    Varlink owner(dir / "calibd.sock");
    auto started = start_session(owner, serials[0], {{"detach", true}});
    ASSERT_TRUE(started.contains("parameters")) << started.dump();
    EXPECT_EQ(started["parameters"]["detach"], true);
    id = started["parameters"]["session"];
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  EXPECT_FALSE(is_terminal_state(session_summary(dir, id)["state"])) << session_summary(dir, id).dump();
  calibd->kill(SIGKILL);
  calibd = start_calibd_with(dir, {}, "calibd2.log");
  ASSERT_EQ(wait_devices(dir, 1).size(), 1U);
  const json s = session_summary(dir, id);
  EXPECT_FALSE(is_terminal_state(s["state"])) << s.dump() << calibd->output();
  EXPECT_EQ(s["detach"], true);
  auto [rc, out] = run_calibctl(dir, {"abort", "--socket", dir / "calibd.sock", id}, 20, "abort.out");
  EXPECT_EQ(rc, 0) << out;
  EXPECT_TRUE(wait_for([&] { return session_summary(dir, id)["state"] == "aborted"; }, 5));
  EXPECT_EQ(session_summary(dir, id)["abort_reason"], "requested");
}

TEST(SessionOwnership, IdleTimeoutFromTheConfigAbortsAStalledSession) {
  TempDir dir;
  {
    std::ofstream cfg(dir / "calibd.json");
    cfg << R"({"session": {"idle_timeout_s": 2}})";
  }
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {"--config", dir / "calibd.json"});
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  Varlink owner(dir / "calibd.sock");  // stays connected: only the idle timeout can end it
  auto started = start_session(owner, serials[0]);
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  EXPECT_EQ(started["parameters"]["idle_timeout_s"], 2.0);
  const auto t0 = Clock::now();
  const auto seen = follow_to_end(dir, started["parameters"]["session"], 20);
  const double took_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ASSERT_FALSE(seen.empty());
  EXPECT_EQ(seen.back()["state"], "aborted") << seen.back().dump();
  EXPECT_EQ(seen.back().value("abort_reason", ""), "idle_timeout");
  EXPECT_LT(took_s, 15.0);
  EXPECT_TRUE(wait_for([&] { return device_entry(dir)["state"] == "streaming"; }, 5));
}

// calibctl calibrate, interrupted: SIGINT / SIGTERM / SIGHUP abort the session it owns and
// exit 128 + n; with --detach the same signals leave the session running.
struct SignalCase {
  int sig;
  int status;
  bool detach;
};

void PrintTo(const SignalCase& c, std::ostream* os) {
  *os << sigabbrev_np(c.sig) << (c.detach ? " --detach" : "") << " → " << c.status;
}

class CalibctlSignals : public ::testing::TestWithParam<SignalCase> {};

TEST_P(CalibctlSignals, SignalEndsCalibrateAsDocumented) {
  const auto [sig, status, detach] = GetParam();
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U);
  std::vector<std::string> args = {
      Binaries{}.calibctl, "calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "12",
      "--collect-s",       "0.5"};
  if (detach) args.push_back("--detach");
  UidProcess ctl(0, args, dir / "calibrate.out");
  const std::string id = wait_newest_session(dir);
  ASSERT_FALSE(id.empty()) << ctl.output();
  ASSERT_TRUE(wait_for([&] { return ctl.output().find("Pose ") != std::string::npos; }, 10)) << ctl.output();
  ctl.signal(sig);
  EXPECT_EQ(ctl.wait(15), status) << ctl.output();
  const json s = session_summary(dir, id);
  if (detach) {
    EXPECT_FALSE(is_terminal_state(s["state"])) << s.dump();
    EXPECT_NE(ctl.output().find("calibctl attach " + id), std::string::npos) << ctl.output();
  } else {
    EXPECT_EQ(s["state"], "aborted") << s.dump();
    EXPECT_EQ(s["abort_reason"], "requested");
    EXPECT_NE(ctl.output().find("aborted"), std::string::npos) << ctl.output();
    EXPECT_EQ(device_entry(dir)["state"], "streaming");
  }
}

INSTANTIATE_TEST_SUITE_P(Signals, CalibctlSignals,
                         ::testing::Values(SignalCase{SIGINT, 130, false}, SignalCase{SIGTERM, 143, false},
                                           SignalCase{SIGHUP, 129, false}, SignalCase{SIGINT, 130, true},
                                           SignalCase{SIGTERM, 143, true}),
                         [](const auto& info) {
                           return std::string(sigabbrev_np(info.param.sig)) + (info.param.detach ? "Detached" : "");
                         });

TEST(CalibctlSessionCommands, SessionsSkipRedoConfirmThenAttachFinishesTheSession) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U);
  const std::string sock = dir / "calibd.sock";
  std::string id;
  {
    // A detached session whose calibctl is gone (a rig script that reconnects later); 2 s per
    // pose leave time to confirm a pose while it is being collected.
    Process ctl({Binaries{}.calibctl, "calibrate", "--socket", sock, serials[0], "--plan", "12", "--collect-s", "2",
                 "--detach"},
                dir / "calibrate.out");  // killed below: SIGKILL, no chance to say anything
    id = wait_newest_session(dir);
    ASSERT_FALSE(id.empty());
    // The fixture rests in a pose of the plan: it is collected on its own.
    ASSERT_TRUE(wait_for([&] { return session_summary(dir, id).value("poses_done", 0) >= 1; }, 20));
    ctl.kill(SIGKILL);
  }
  auto [lrc, table] = run_calibctl(dir, {"sessions", "--socket", sock}, 20, "sessions.out");
  ASSERT_EQ(lrc, 0) << table;
  EXPECT_NE(table.find("SESSION"), std::string::npos) << table;
  EXPECT_NE(table.find(id), std::string::npos) << table;
  EXPECT_NE(table.find("1/12"), std::string::npos) << table;
  auto [jrc, listing] = run_calibctl(dir, {"sessions", "--socket", sock, "--format", "json"}, 20, "sessions.json");
  ASSERT_EQ(jrc, 0) << listing;
  const json list = json::parse(listing);
  ASSERT_TRUE(list.is_array() && !list.empty()) << listing;
  EXPECT_EQ(list[0]["session"], id);
  EXPECT_EQ(list[0]["detach"], true);

  auto [src, skipped] = run_calibctl(dir, {"skip", "--socket", sock, id, "12"}, 20, "skip.out");
  EXPECT_EQ(src, 0) << skipped;
  EXPECT_NE(skipped.find("pose 12 skipped"), std::string::npos) << skipped;
  auto [rrc, redone] = run_calibctl(dir, {"redo", "--socket", sock, id}, 20, "redo.out");
  EXPECT_EQ(rrc, 0) << redone;
  EXPECT_NE(redone.find("will be collected again"), std::string::npos) << redone;
  auto [crc, confirmed] = run_calibctl(dir, {"confirm", "--socket", sock, id}, 20, "confirm.out");
  EXPECT_EQ(crc, 0) << confirmed;
  auto [badrc, bad] = run_calibctl(dir, {"skip", "--socket", sock, id, "12"}, 20, "skip-again.out");
  EXPECT_EQ(badrc, 1) << "pose 12 is no longer pending: " << bad;

  // attach drives the rig through the remaining poses and prints the outcome.
  auto [arc, attached] = run_calibctl(
      dir, {"attach", "--socket", sock, id, "--rig", "unix:" + (dir / "rig.sock"), "--json"}, 120, "attach.out");
  ASSERT_EQ(arc, 0) << attached << calibd->output();
  const json r = json::parse(attached.substr(attached.find('{')));
  EXPECT_EQ(r["state"], "done");
  ASSERT_TRUE(r["devices"][0]["result"].is_object());
  EXPECT_EQ(r["devices"][0]["result"]["poses"].size(), 11U) << "12 planned, one skipped";
}
