// SPDX-License-Identifier: MIT
// Contract: the socket's permissions, SO_PEERCRED and the role rule (docs/access.md). Admin
// methods from a non-admin peer and operator methods from a peer without a role get
// io.calibd.PermissionDenied with the required and actual role and a sentence; a live socket
// is never stolen; a stale one is replaced.
#include <grp.h>
#include <sys/stat.h>
#include <sys/wait.h>

#include <functional>

#include "test_server.hpp"

namespace calib::contract {
namespace {

control::ServerOptions non_admin_options() {
  control::ServerOptions o;
  o.root_is_admin = false;
  o.admin_uids = {::getuid() + 1};  // somebody else
  return o;
}

// One call of `method` (no parameters) on a fresh TestServer started with `o`.
Result<calibctl::VarlinkMessage> call_on_fresh_server(const control::ServerOptions& o, const std::string& method) {
  TestServer server(o);
  if (auto ok = server.start(); !ok) return std::unexpected(ok.error());
  auto client = server.connect();
  return client.call(method, json::object(), 2000);
}

// Runs `peer` in a forked child as uid `uid`, gid `gid` and no supplementary groups: its exit
// status (10 when the credentials cannot be set), or -1 when the child could not be run or
// did not exit normally.
int exit_status_as_peer(uid_t uid, gid_t gid, const std::function<int()>& peer) {
  const pid_t pid = ::fork();
  if (pid < 0) return -1;
  if (pid == 0) {
    if (::setgroups(0, nullptr) != 0 || ::setgid(gid) != 0 || ::setuid(uid) != 0) _exit(10);
    _exit(peer());
  }
  int status = 0;
  if (::waitpid(pid, &status, 0) != pid || !WIFEXITED(status)) return -1;
  return WEXITSTATUS(status);
}

TEST(Security, AdminMethodFromNonAdminPeerIsPermissionDenied) {
  TestServer server(non_admin_options());
  ASSERT_TRUE(server.start());
  auto client = server.connect();
  auto r = client.call("test.echo.Admin", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "io.calibd.PermissionDenied");
  EXPECT_EQ(r->parameters.at("method"), "test.echo.Admin");
  EXPECT_EQ(r->parameters.at("uid"), ::getuid());
  // Ordinary methods still work and see the peer's credentials.
  r = client.call("test.echo.Echo", {{"value", 1}}, 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->parameters.at("uid"), ::getuid());
  EXPECT_EQ(r->parameters.at("admin"), false);
}

TEST(Security, ConfiguredAdminUidMayCallAdminMethods) {
  control::ServerOptions o;
  o.root_is_admin = false;
  o.admin_uids = {::getuid()};
  auto r = call_on_fresh_server(o, "test.echo.Admin");
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->error.empty()) << r->error;
  EXPECT_EQ(r->parameters.at("done"), true);
}

TEST(Security, AdminGroupMembershipGrantsAdmin) {
  group* gr = ::getgrgid(::getgid());
  ASSERT_NE(gr, nullptr);
  control::ServerOptions o;
  o.root_is_admin = false;
  o.admin_group = gr->gr_name;
  auto r = call_on_fresh_server(o, "test.echo.Admin");
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->error.empty()) << r->error;
}

TEST(Security, OperatorMethodFromAPeerWithoutARoleIsRefusedWithASentence) {
  control::ServerOptions o = non_admin_options();
  o.operator_group = "calibd-no-such-operators";
  o.admin_group = "calibd-no-such-admins";
  TestServer server(o);
  ASSERT_TRUE(server.start());
  auto client = server.connect();
  auto r = client.call("test.echo.Operate", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "io.calibd.PermissionDenied");
  EXPECT_EQ(r->parameters.at("required"), "operator");
  EXPECT_EQ(r->parameters.at("role"), "none");
  const std::string reason = r->parameters.at("reason");
  EXPECT_NE(reason.find("Operate needs operator rights"), std::string::npos) << reason;
  EXPECT_NE(reason.find("'calibd-no-such-operators' (no such group)"), std::string::npos) << reason;
  EXPECT_NE(reason.find("uid " + std::to_string(::getuid())), std::string::npos) << reason;
  // What needs no role (and the introspection) still answers.
  r = client.call("test.echo.Echo", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->parameters.at("role"), "none");
  r = client.call("org.varlink.service.GetInfo", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->error.empty()) << r->error;
}

TEST(Security, OperatorGroupMemberOperatesButIsRefusedAdmin) {
  group* gr = ::getgrgid(::getgid());
  ASSERT_NE(gr, nullptr);
  control::ServerOptions o = non_admin_options();
  o.operator_group = gr->gr_name;
  TestServer server(o);
  ASSERT_TRUE(server.start());
  auto client = server.connect();
  auto r = client.call("test.echo.Operate", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->error.empty()) << r->error;
  r = client.call("test.echo.Admin", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "io.calibd.PermissionDenied");
  EXPECT_EQ(r->parameters.at("required"), "admin");
  EXPECT_EQ(r->parameters.at("role"), "operator");
  EXPECT_NE(r->parameters.at("reason").get<std::string>().find("is an operator"), std::string::npos);
}

TEST(Security, WithoutAnOperatorGroupEveryPeerOperates) {
  auto r = call_on_fresh_server(non_admin_options(), "test.echo.Operate");  // operator_group empty
  ASSERT_TRUE(r);
  EXPECT_TRUE(r->error.empty()) << r->error;
}

TEST(Security, SocketMode0666GivesA0755Directory) {
  control::ServerOptions o;
  o.socket_mode = 0666;
  TestServer server(o);
  ASSERT_TRUE(server.start());
  struct stat st {};
  ASSERT_EQ(::stat(server.socket_path().c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0666u);
  ASSERT_EQ(::stat((server.dir() / "run").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0755u);
}

TEST(Security, SocketIs0660InA0750Directory) {
  TestServer server;
  ASSERT_TRUE(server.start());
  struct stat st {};
  ASSERT_EQ(::stat(server.socket_path().c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);
  ASSERT_EQ(::stat((server.dir() / "run").c_str(), &st), 0);
  EXPECT_EQ(st.st_mode & 0777, 0750u);
}

TEST(Security, UnknownSocketGroupFailsToStart) {
  control::ServerOptions o;
  o.socket_group = "no-such-group-calibd";
  TestServer server(o);
  auto ok = server.start();
  ASSERT_FALSE(ok);
  EXPECT_EQ(ok.error().code, ErrorCode::kNotFound);
}

TEST(Security, LiveSocketIsNotStolenStaleSocketIsReplaced) {
  TestServer first;
  ASSERT_TRUE(first.start());
  runtime::EventLoop loop;
  control::ServerOptions o;
  o.socket_path = first.socket_path();
  {
    control::VarlinkServer second(loop, o);
    auto ok = second.start();
    ASSERT_FALSE(ok);
    EXPECT_EQ(ok.error().code, ErrorCode::kBusy);
  }
  EXPECT_TRUE(std::filesystem::exists(first.socket_path())) << "refused server removed the live socket";
  // A socket file nobody listens on (crashed daemon) is replaced.
  const std::string stale = (first.dir() / "stale.sock").string();
  {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, stale.c_str(), stale.size() + 1);
    ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr), 0);
    ::close(fd);
  }
  o.socket_path = stale;
  control::VarlinkServer third(loop, o);
  EXPECT_TRUE(third.start());
  third.stop();
  EXPECT_FALSE(std::filesystem::exists(stale)) << "stop() leaves the socket file behind";
}

// With root privileges, a real unprivileged peer (uid/gid nobody, allowed in through the
// socket group) is refused admin methods even though root_is_admin is on.
TEST(Security, RealUnprivilegedPeerIsRefusedAdmin) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create an unprivileged peer";
  group* nog = ::getgrnam("nogroup");
  if (nog == nullptr) GTEST_SKIP() << "no 'nogroup' group";
  control::ServerOptions o;
  o.socket_group = "nogroup";
  TestServer server(o);
  ASSERT_TRUE(server.start());
  // The temp dir itself must be traversable by the child.
  ::chmod(server.dir().c_str(), 0755);
  const std::string path = server.socket_path();
  const int status = exit_status_as_peer(65534, nog->gr_gid, [&] {
    auto client = calibctl::VarlinkClient::connect(path);
    if (!client) return 11;
    auto denied = client->call("test.echo.Admin", json::object(), 2000);
    if (!denied || denied->error != "io.calibd.PermissionDenied") return 12;
    auto echo = client->call("test.echo.Echo", json::object(), 2000);
    if (!echo || echo->parameters.value("uid", -1) != 65534) return 13;
    return 0;
  });
  EXPECT_EQ(status, 0) << "-1 no child or no exit, 10 setuid, 11 connect, 12 not denied, 13 wrong uid";
}

// Without the socket group, an unprivileged peer cannot even connect (0660 root:root).
TEST(Security, PeerOutsideTheSocketGroupCannotConnect) {
  if (::geteuid() != 0) GTEST_SKIP() << "needs root to create an unprivileged peer";
  TestServer server;
  ASSERT_TRUE(server.start());
  ::chmod(server.dir().c_str(), 0755);
  const std::string path = server.socket_path();
  const int status = exit_status_as_peer(65534, 65534, [&] { return calibctl::VarlinkClient::connect(path) ? 1 : 0; });
  EXPECT_EQ(status, 0) << "-1 no child or no exit, 1 connected, 10 setuid";
}

}  // namespace
}  // namespace calib::contract
