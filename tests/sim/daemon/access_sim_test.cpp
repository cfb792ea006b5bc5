// SPDX-License-Identifier: MIT
// Operators who are not root (issue 12 §4, issue 13 finding 8; docs/access.md), through the
// real mock_device, calibd and calibctl: the test creates three real users and two groups
// (useradd/groupadd, unique names, removed at the end) and runs calibctl as each of them
// (fork, setgroups, setgid, setuid, exec). Both sides of every line are checked: an operator
// runs a session and is refused a write, an admin writes, a user in neither group is refused
// a session (and may still introspect), and a device an operator holds is DeviceBusy to an
// admin, naming the session and its owner, until the admin aborts it. AccessRoles.* need root
// (skipped otherwise, with the reason); AccessConfig.* (a bad socket_mode) does not.
#include <grp.h>
#include <gtest/gtest.h>
#include <pwd.h>
#include <sys/stat.h>

#include <fstream>

#include "session_control_harness.hpp"

using namespace calib::simtest;

namespace {

// Runs a command of the shadow tools (useradd, groupadd, userdel, groupdel) quietly; a few
// tries, since another process may hold /etc/passwd's lock for a moment.
bool run_tool(std::vector<std::string> args) {
  for (int attempt = 0; attempt < 5; ++attempt) {
    Process p(args, "/dev/null");
    const int rc = p.wait(30);
    if (rc == 0) return true;
    if (rc != 1 && rc != 10) return false;  // 1: cannot lock or update the files; 10: cannot update the group file
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return false;
}

std::optional<std::string> missing_tool() {
  for (const char* tool : {"/usr/sbin/useradd", "/usr/sbin/groupadd", "/usr/sbin/userdel", "/usr/sbin/groupdel"}) {
    if (::access(tool, X_OK) != 0) return std::string(tool);
  }
  return std::nullopt;
}

// The users and groups of one test, named with this process's pid; removed on destruction.
class TestAccounts {
 public:
  TestAccounts() : tag_(std::to_string(::getpid())) {}
  ~TestAccounts() {
    for (const auto& u : users_) run_tool({"/usr/sbin/userdel", u});
    for (const auto& g : groups_) run_tool({"/usr/sbin/groupdel", g});
  }
  TestAccounts(const TestAccounts&) = delete;
  TestAccounts& operator=(const TestAccounts&) = delete;

  std::string group(const std::string& stem) {
    const std::string name = stem + tag_;
    run_tool({"/usr/sbin/groupdel", name});  // a leftover of a killed run with the same pid
    if (run_tool({"/usr/sbin/groupadd", name})) groups_.push_back(name);
    return name;
  }

  // A user without a home or a login shell, in `groups` (may be empty); its credentials as a
  // login would give them (passwd gid, getgrouplist).
  std::optional<Credentials> user(const std::string& stem, const std::vector<std::string>& groups, std::string& name) {
    name = stem + tag_;
    run_tool({"/usr/sbin/userdel", name});
    std::vector<std::string> args = {"/usr/sbin/useradd", "--no-create-home", "--shell", "/usr/sbin/nologin", "-N"};
    if (!groups.empty()) {
      std::string list;
      for (const auto& g : groups) list += (list.empty() ? "" : ",") + g;
      args.insert(args.end(), {"-G", list});
    }
    args.push_back(name);
    if (!run_tool(args)) return std::nullopt;
    users_.push_back(name);
    const passwd* pw = ::getpwnam(name.c_str());
    if (pw == nullptr) return std::nullopt;
    Credentials who{pw->pw_uid, pw->pw_gid, {}};
    int count = 64;
    who.groups.resize(static_cast<std::size_t>(count));
    if (::getgrouplist(name.c_str(), pw->pw_gid, who.groups.data(), &count) < 0) return std::nullopt;
    who.groups.resize(static_cast<std::size_t>(count));
    return who;
  }

 private:
  std::string tag_;
  std::vector<std::string> users_;
  std::vector<std::string> groups_;
};

// The accounts, a rigged mock and a calibd whose roles are the test's groups, with its socket
// open to every local user (socket_mode 0666: the daemon decides, per request).
struct Station {
  TempDir dir;
  TestAccounts accounts;
  std::string operators, admins;
  std::string operator_name, admin_name, stranger_name;
  std::optional<Credentials> op, admin, stranger;
  std::unique_ptr<Process> mock, calibd;
  std::vector<std::string> serials;
  std::string sock;

  bool start() {
    operators = accounts.group("cdtops");
    admins = accounts.group("cdtadm");
    op = accounts.user("cdtop", {operators}, operator_name);
    admin = accounts.user("cdtad", {admins}, admin_name);
    stranger = accounts.user("cdtno", {}, stranger_name);
    if (!op || !admin || !stranger) return false;
    ::chmod(dir.path.c_str(), 0755);
    {
      std::ofstream cfg(dir / "calibd.json");
      cfg << json{{"operator_group", operators}, {"admin_group", admins}, {"socket_mode", "0666"}}.dump();
    }
    mock = start_mock_device(dir, {}, "mock.log");
    ::chmod((dir / "rig.sock").c_str(), 0666);  // calibctl --rig drives it as the test's users
    calibd = start_calibd_with(dir, {"--config", dir / "calibd.json"});
    serials = wait_devices(dir, 1);
    sock = dir / "calibd.sock";
    return serials.size() == 1;
  }
};

#define START_STATION_OR_SKIP(s)                                                               \
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create users and run calibctl as them"; \
  if (auto tool = missing_tool()) GTEST_SKIP() << "no " << *tool << " (the passwd package)";   \
  Station s;                                                                                   \
  ASSERT_TRUE(s.start()) << (s.calibd ? s.calibd->output() : "useradd/groupadd failed")

}  // namespace

TEST(AccessRoles, OperatorRunsASessionAndIsRefusedAWriteAdminWritesStrangerIsRefused) {
  START_STATION_OR_SKIP(s);
  struct stat st {};
  ASSERT_EQ(::stat(s.sock.c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0666U) << "socket_mode from the config";

  // Neither group: refused a session and even the device list, with a sentence naming the groups.
  auto [nrc, nout] =
      run_calibctl_as(*s.stranger, s.dir, {"calibrate", "--socket", s.sock, s.serials[0]}, "stranger-calibrate.out");
  EXPECT_EQ(nrc, 1) << nout;
  EXPECT_NE(nout.find("permission denied: StartSession needs operator rights"), std::string::npos) << nout;
  EXPECT_NE(nout.find("'" + s.operators + "'"), std::string::npos) << nout;
  EXPECT_NE(nout.find("(" + s.stranger_name + ") has neither role"), std::string::npos) << nout;
  EXPECT_EQ(nout.find("io.calibd."), std::string::npos) << "raw error: " << nout;
  auto [drc, dout] = run_calibctl_as(*s.stranger, s.dir, {"devices", "--socket", s.sock}, "stranger-devices.out");
  EXPECT_EQ(drc, 1) << dout;
  EXPECT_NE(dout.find("ListDevices needs operator rights"), std::string::npos) << dout;
  // The harmless reads: introspection only.
  const json info = varlink_call_as(s.stranger->uid, s.sock, "org.varlink.service.GetInfo", json::object());
  EXPECT_TRUE(info.contains("parameters")) << info.dump();
  const json denied = varlink_call_as(s.stranger->uid, s.sock, "io.calibd.ListSessions", json::object());
  EXPECT_EQ(denied.value("error", ""), "io.calibd.PermissionDenied") << denied.dump();
  EXPECT_EQ(denied["parameters"].value("required", ""), "operator") << denied.dump();
  EXPECT_EQ(denied["parameters"].value("role", ""), "none") << denied.dump();

  // The operator lists devices and runs a session to its result.
  auto [lrc, lout] = run_calibctl_as(*s.op, s.dir, {"devices", "--socket", s.sock}, "op-devices.out");
  EXPECT_EQ(lrc, 0) << lout;
  EXPECT_NE(lout.find(s.serials[0]), std::string::npos) << lout;
  auto [crc, cout] = run_calibctl_as(*s.op, s.dir,
                                     {"calibrate", "--socket", s.sock, s.serials[0], "--plan", "12", "--collect-s",
                                      "0.5", "--rig", "unix:" + (s.dir / "rig.sock"), "--json"},
                                     "op-calibrate.out", 120);
  ASSERT_EQ(crc, 0) << cout << s.calibd->output();
  const json r = json::parse(cout.substr(cout.find('{')));
  const json& d = r["devices"][0];
  ASSERT_TRUE(d["result"].is_object()) << cout;
  EXPECT_FALSE(d["written"].get<bool>());
  EXPECT_EQ(session_summary(s.dir, r["session"])["owner_uid"], s.op->uid);
  {
    std::ofstream f(s.dir / "solve.json");
    f << d["result"].dump();
  }
  auto [rrc, rout] =
      run_calibctl_as(*s.op, s.dir, {"result", "--socket", s.sock, r["session"], "--json"}, "op-result.out");
  EXPECT_EQ(rrc, 0) << rout;

  // ... and is refused every write: a session with --write, and a direct write.
  auto [wrc, wout] =
      run_calibctl_as(*s.op, s.dir, {"calibrate", "--socket", s.sock, s.serials[0], "--plan", "12", "--write", "--yes"},
                      "op-calibrate-write.out");
  EXPECT_EQ(wrc, 1) << wout;
  EXPECT_NE(wout.find("with write: true needs admin rights"), std::string::npos) << wout;
  EXPECT_NE(wout.find("(" + s.operator_name + ") is an operator"), std::string::npos) << wout;
  auto [frc, fout] = run_calibctl_as(
      *s.op, s.dir, {"write", "--socket", s.sock, s.serials[0], "--from", s.dir / "solve.json", "--yes"},
      "op-write.out");
  EXPECT_EQ(frc, 1) << fout;
  EXPECT_NE(fout.find("permission denied: WriteCalibration needs admin rights"), std::string::npos) << fout;
  EXPECT_NE(fout.find("'" + s.admins + "'"), std::string::npos) << fout;

  // The admin writes the operator's result.
  auto [arc, aout] = run_calibctl_as(
      *s.admin, s.dir, {"write", "--socket", s.sock, s.serials[0], "--from", s.dir / "solve.json", "--yes", "--json"},
      "admin-write.out", 60);
  ASSERT_EQ(arc, 0) << aout << s.calibd->output();
  const json w = json::parse(aout.substr(aout.find('{')));
  EXPECT_EQ(w["generation"], 1);
  EXPECT_TRUE(w["verified"].get<bool>());
}

TEST(AccessRoles, ADeviceAnOperatorHoldsIsBusyToAnAdminWhoMayAbortTheHolder) {
  START_STATION_OR_SKIP(s);
  // The operator starts a detached session and goes away; the device is held.
  const json started = varlink_call_as(s.op->uid, s.sock, "io.calibd.StartSession",
                                       {{"devices", s.serials}, {"plan", "12"}, {"detach", true}});
  ASSERT_TRUE(started.contains("parameters")) << started.dump() << s.calibd->output();
  const std::string id = started["parameters"]["session"];

  // The admin's session is refused: DeviceBusy names the session, its owner and the way out.
  const json busy = varlink_call_as(s.admin->uid, s.sock, "io.calibd.StartSession", {{"devices", s.serials}});
  ASSERT_EQ(busy.value("error", ""), "io.calibd.DeviceBusy") << busy.dump();
  EXPECT_EQ(busy["parameters"]["session"], id);
  EXPECT_EQ(busy["parameters"]["owner_uid"], s.op->uid);
  auto [brc, bout] =
      run_calibctl_as(*s.admin, s.dir, {"calibrate", "--socket", s.sock, s.serials[0]}, "admin-busy.out");
  EXPECT_EQ(brc, 1) << bout;
  EXPECT_NE(bout.find("held by session " + id + " of uid " + std::to_string(s.op->uid) + " (" + s.operator_name + ")"),
            std::string::npos)
      << bout;
  EXPECT_NE(bout.find("calibctl abort " + id), std::string::npos) << bout;

  // A user with neither role may not free it ...
  const json not_theirs = varlink_call_as(s.stranger->uid, s.sock, "io.calibd.Abort", {{"session", id}});
  EXPECT_EQ(not_theirs.value("error", ""), "io.calibd.PermissionDenied") << not_theirs.dump();
  // ... the admin may, and then gets the device.
  auto [arc, aout] = run_calibctl_as(*s.admin, s.dir, {"abort", "--socket", s.sock, id}, "admin-abort.out");
  EXPECT_EQ(arc, 0) << aout;
  EXPECT_TRUE(wait_for([&] { return session_summary(s.dir, id)["state"] == "aborted"; }, 5));
  const json mine = varlink_call_as(s.admin->uid, s.sock, "io.calibd.StartSession",
                                    {{"devices", s.serials}, {"plan", "12"}, {"detach", true}});
  ASSERT_TRUE(mine.contains("parameters")) << mine.dump();
  EXPECT_EQ(mine["parameters"]["owner_uid"], s.admin->uid);
  Varlink root(s.sock);
  root.call("io.calibd.Abort", {{"session", mine["parameters"]["session"]}});
}

TEST(AccessConfig, ASocketModeThatIsNotAnOctalOwnerWritableModeStopsTheDaemonWithTheReason) {
  for (const char* mode : {"0777x", "rw-rw-rw-", "0066", "1777", ""}) {
    TempDir dir;
    {
      std::ofstream cfg(dir / "calibd.json");
      cfg << json{{"socket_mode", mode}}.dump();
    }
    Process calibd({Binaries{}.calibd, "--config", dir / "calibd.json", "--socket", dir / "calibd.sock", "--db",
                    dir / "calibd.db", "--no-discover"},
                   dir / "calibd.log");
    EXPECT_EQ(calibd.wait(10), 1) << mode;
    EXPECT_NE(calibd.output().find("socket_mode: an octal mode"), std::string::npos) << mode << ": " << calibd.output();
    EXPECT_FALSE(std::filesystem::exists(dir / "calibd.sock")) << mode;
  }
}
