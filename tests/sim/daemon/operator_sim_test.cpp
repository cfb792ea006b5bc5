// SPDX-License-Identifier: MIT
// The operator's side through the real binaries (issue 12 §5, issue 13 finding 8): only a
// session's owner or an admin may control it; calibd and calibctl agree on the default socket
// of a user without XDG_RUNTIME_DIR; calibctl's usage errors exit 2; calibrate --latitude /
// --height; a retry line says its reason once; watch ends with the result table.
// The tests that act as other users need root (they fork, setuid and exec) and skip otherwise.
#include <gtest/gtest.h>

#include <fstream>

#include "session_control_harness.hpp"

using namespace calib::simtest;

namespace {

// uids without passwd entries: setuid needs none, and no real user is touched.
constexpr uid_t kOwnerUid = 47101;
constexpr uid_t kOtherUid = 47102;
constexpr uid_t kConfiguredAdminUid = 47103;
constexpr uid_t kSocketUserUid = 47104;

}  // namespace

TEST(SessionRights, OnlyTheOwnerOrAnAdminMayAbortSkipRedoOrConfirm) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run calibctl as other uids";
  TempDir dir;
  {
    std::ofstream cfg(dir / "calibd.json");
    // These uids have no passwd entries, hence no groups: with an empty operator_group every
    // peer that can open the socket is an operator (docs/access.md), which is what this test
    // of ownership needs; access_sim_test.cpp covers the roles.
    cfg << R"({"operator_group": "", "admin_uids": [)" << kConfiguredAdminUid << "]}";
  }
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {"--config", dir / "calibd.json"});
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  open_socket_to_everyone(dir);
  const std::string sock = dir / "calibd.sock";

  // The owner starts a detached session and goes away (its connection closes at once).
  const json started = varlink_call_as(kOwnerUid, sock, "io.calibd.StartSession",
                                       {{"devices", serials}, {"plan", "12"}, {"collect_s", 0.5}, {"detach", true}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump();
  const std::string id = started["parameters"]["session"];
  EXPECT_EQ(session_summary(dir, id)["owner_uid"], kOwnerUid);

  for (const std::vector<std::string>& cmd :
       std::vector<std::vector<std::string>>{{"abort", id}, {"skip", id, "12"}, {"redo", id, "1"}, {"confirm", id}}) {
    std::vector<std::string> args = {cmd[0], "--socket", sock};
    args.insert(args.end(), cmd.begin() + 1, cmd.end());
    auto [rc, out] = run_calibctl_as(kOtherUid, dir, args, "other-" + cmd[0] + ".out");
    EXPECT_EQ(rc, 1) << cmd[0] << ": " << out;
    EXPECT_NE(out.find("permission denied"), std::string::npos) << out;
    EXPECT_NE(out.find("belongs to uid " + std::to_string(kOwnerUid)), std::string::npos) << out;
  }
  // The same on the socket itself, for every control method.
  for (const char* method : {"io.calibd.Abort", "io.calibd.SkipPose", "io.calibd.RedoPose", "io.calibd.ConfirmPose"}) {
    const json r = varlink_call_as(kOtherUid, sock, method, {{"session", id}, {"pose_index", 11}});
    EXPECT_EQ(r.value("error", ""), "io.calibd.PermissionDenied") << method << " " << r.dump();
  }
  EXPECT_FALSE(is_terminal_state(session_summary(dir, id)["state"]));

  auto [orc, oout] = run_calibctl_as(kOwnerUid, dir, {"skip", "--socket", sock, id, "12"}, "owner-skip.out");
  EXPECT_EQ(orc, 0) << oout;
  auto [arc, aout] = run_calibctl_as(kConfiguredAdminUid, dir, {"abort", "--socket", sock, id}, "admin-abort.out");
  EXPECT_EQ(arc, 0) << aout;
  EXPECT_TRUE(wait_for([&] { return session_summary(dir, id)["state"] == "aborted"; }, 5));

  // root is an admin too.
  Varlink v(sock);
  auto again = v.call("io.calibd.StartSession", {{"devices", serials}, {"plan", "12"}});
  ASSERT_TRUE(again.contains("parameters")) << again.dump();
  auto [rrc, rout] = run_calibctl(dir, {"abort", "--socket", sock, again["parameters"]["session"]}, 20, "root.out");
  EXPECT_EQ(rrc, 0) << rout;
}

TEST(DefaultSocket, CalibdAndCalibctlAgreeForAUserWithoutXdgRuntimeDir) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to run both as another uid";
  TempDir dir;
  ::chmod(dir.path.c_str(), 0777);
  const std::string user_dir = "/tmp/calibd-" + std::to_string(kSocketUserUid);
  std::filesystem::remove_all(user_dir);
  {
    // Neither binary gets XDG_RUNTIME_DIR (a cron job, an ssh command without a session).
    UidProcess calibd(kSocketUserUid, {Binaries{}.calibd, "--db", dir / "user.db", "--no-discover"},
                      dir / "calibd.log");
    int rc = -1;
    std::string out;
    wait_for(
        [&] {
          std::tie(rc, out) = run_calibctl_as(kSocketUserUid, dir, {"devices", "--json"}, "devices.out");
          return rc == 0;
        },
        10);
    EXPECT_EQ(rc, 0) << out << calibd.output();
    EXPECT_TRUE(std::filesystem::exists(user_dir + "/calibd.sock"));
    calibd.kill(SIGTERM);
  }
  std::filesystem::remove_all(user_dir);
}

TEST(CalibctlUsage, UsageErrorsExitTwoAsDocumented) {
  TempDir dir;
  const std::vector<std::vector<std::string>> usage_errors = {
      {"calibrate"},                                         // a required argument is missing
      {"no-such-command"},                                   // unknown sub-command
      {"sessions", "--format", "xml"},                       // a value outside its set
      {"calibrate", "X", "--g", "9.8", "--latitude", "45"},  // options that exclude each other
      {"calibrate", "X", "--height", "10"},                  // --height needs --latitude
      {"skip", "S", "0"},                                    // poses are numbered from 1
  };
  for (const auto& args : usage_errors) {
    auto [rc, out] = run_calibctl(dir, args, 10, "usage.out");
    EXPECT_EQ(rc, 2) << args[0] << " " << (args.size() > 1 ? args[1] : "") << ": " << out;
  }
  EXPECT_EQ(run_calibctl(dir, {"--help"}, 10, "help.out").first, 0);
}

TEST(CalibctlOperatorText, LatitudeGivesWgs84GravityAndWatchEndsWithTheResultTable) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U);
  const std::string sock = dir / "calibd.sock";
  auto [rc, out] = run_calibctl(
      dir,
      {"calibrate", "--socket", sock, serials[0], "--plan", "6", "--model", "m12", "--method", "six-position",
       "--collect-s", "0.5", "--rig", "unix:" + (dir / "rig.sock"), "--latitude", "45", "--height", "100", "--json"},
      120, "calibrate.out");
  ASSERT_EQ(rc, 0) << out << calibd->output();
  const json r = json::parse(out.substr(out.find('{')));
  const json& result = r["devices"][0]["result"];
  ASSERT_TRUE(result.is_object()) << out;
  // Somigliana at 45° (9.8061978 m/s²) with the free-air correction for 100 m, computed
  // independently of the solver.
  EXPECT_NEAR(result["g_mps2"].get<double>(), 9.8058892, 1e-5) << result["g_mps2"];
  EXPECT_EQ(result["g_source"], "wgs84");

  // watch of that (finished) session, human mode: the events, then the table.
  auto [wrc, watched] = run_calibctl(dir, {"watch", "--socket", sock, r["session"]}, 20, "watch.out");
  EXPECT_EQ(wrc, 0) << watched;
  const auto finished = watched.find("finished: done");
  ASSERT_NE(finished, std::string::npos) << watched;
  EXPECT_NE(watched.find("verdict: ACCEPTED", finished), std::string::npos) << watched;
}

TEST(CalibctlOperatorText, RetryLineSaysWhatHappenedOnce) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U);
  {
    // Half way between +X up and +Z up: on no pose of the six-face plan.
    Rig rig(dir / "rig.sock");
    ASSERT_TRUE(rig.ok());
    ASSERT_TRUE(rig.move({0.7071068, 0.0, 0.7071068}, 0.3).value("ok", false));
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
  }
  UidProcess ctl(0,
                 {Binaries{}.calibctl, "calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "6",
                  "--model", "m12", "--method", "six-position"},
                 dir / "calibrate.out");
  ASSERT_TRUE(wait_for([&] { return ctl.output().find("retry:") != std::string::npos; }, 15)) << ctl.output();
  ctl.signal(SIGINT);
  EXPECT_EQ(ctl.wait(15), 130) << ctl.output();
  const std::string out = ctl.output();
  const auto start = out.find("retry:");
  const std::string line = out.substr(start, out.find('\n', start) - start);
  EXPECT_NE(line.find("not on the plan"), std::string::npos) << line;
  EXPECT_EQ(line.find("not one of the pending poses"), std::string::npos) << "said twice: " << line;
}
