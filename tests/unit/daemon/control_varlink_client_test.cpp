// SPDX-License-Identifier: MIT
// Unit tests of calibctl's VarlinkClient against a scripted fake daemon: replies split at
// every byte or batched, error replies, "continues", timeouts, EOF, malformed replies.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <functional>
#include <thread>

#include "calib/client/varlink_client.hpp"
#include "calib/socket_path.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

// Listens on a temp socket; the script runs on its own thread with the accepted fd.
class FakeDaemon {
 public:
  explicit FakeDaemon(std::function<void(int fd)> script) {
    std::string templ = (std::filesystem::temp_directory_path() / "calibctl-client-XXXXXX").string();
    dir_ = ::mkdtemp(templ.data());
    path_ = dir_ + "/d.sock";
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path_.c_str(), path_.size() + 1);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(listen_fd_, 4) != 0) {
      throw std::runtime_error("bind/listen failed");
    }
    thread_ = std::thread([this, script = std::move(script)] {
      const int fd = ::accept(listen_fd_, nullptr, nullptr);
      if (fd < 0) return;
      script(fd);
      ::close(fd);
    });
  }
  ~FakeDaemon() {
    ::shutdown(listen_fd_, SHUT_RDWR);
    thread_.join();
    ::close(listen_fd_);
    std::filesystem::remove_all(dir_);
  }
  const std::string& path() const { return path_; }

 private:
  std::string dir_;
  std::string path_;
  int listen_fd_ = -1;
  std::thread thread_;
};

std::string read_message(int fd) {
  std::string out;
  char c;
  while (::recv(fd, &c, 1, 0) == 1 && c != '\0') out.push_back(c);
  return out;
}

void write_all(int fd, std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL);
    if (n <= 0) return;
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

TEST(VarlinkClient, SendsNulTerminatedCallAndReadsReplySplitAtEveryByte) {
  std::string received;
  FakeDaemon daemon([&](int fd) {
    received = read_message(fd);
    const std::string reply = std::string(R"({"parameters":{"x":[1,2,3]}})") + '\0';
    for (char c : reply) {
      write_all(fd, std::string_view(&c, 1));
      std::this_thread::sleep_for(std::chrono::microseconds(200));
    }
  });
  auto client = VarlinkClient::connect(daemon.path());
  ASSERT_TRUE(client) << client.error().message;
  auto r = client->call("io.calibd.ListDevices", json::object(), 5000);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->error.empty());
  EXPECT_EQ(r->parameters.at("x"), json::array({1, 2, 3}));
  const auto sent = json::parse(received);
  EXPECT_EQ(sent.at("method"), "io.calibd.ListDevices");
  EXPECT_FALSE(sent.contains("more"));
}

TEST(VarlinkClient, BatchedStreamRepliesAndErrorReply) {
  FakeDaemon daemon([](int fd) {
    const auto call = json::parse(read_message(fd));
    EXPECT_EQ(call.at("more"), true);
    std::string batch;
    batch += std::string(R"({"parameters":{"i":0},"continues":true})") + '\0';
    batch += std::string(R"({"parameters":{"i":1},"continues":true})") + '\0';
    batch += std::string(R"({"parameters":{"i":2}})") + '\0';
    batch += std::string(R"({"error":"io.calibd.SessionNotFound","parameters":{"session":"s"}})") + '\0';
    write_all(fd, batch);
  });
  auto client = VarlinkClient::connect(daemon.path());
  ASSERT_TRUE(client);
  ASSERT_TRUE(client->send("io.calibd.Subscribe", {{"session", "s"}}, /*more=*/true));
  for (int i = 0; i < 3; ++i) {
    auto m = client->receive(2000);
    ASSERT_TRUE(m);
    EXPECT_EQ(m->parameters.at("i"), i);
    EXPECT_EQ(m->continues, i < 2);
  }
  auto e = client->receive(2000);
  ASSERT_TRUE(e);
  EXPECT_EQ(e->error, "io.calibd.SessionNotFound");
  EXPECT_EQ(e->parameters.at("session"), "s");
}

TEST(VarlinkClient, TimeoutEofAndMalformedAreErrors) {
  FakeDaemon daemon([](int fd) {
    read_message(fd);  // first call: no answer within the client's timeout
    read_message(fd);  // second call: a malformed reply
    write_all(fd, std::string_view("nope\0", 5));
    read_message(fd);  // third call: hang up
  });
  auto client = VarlinkClient::connect(daemon.path());
  ASSERT_TRUE(client);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = client->call("a.b.C", json::object(), 100);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_GE(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(90));
  r = client->call("a.b.C", json::object(), 2000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kProtocol);
  r = client->call("a.b.C", json::object(), 2000);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kIo);
}

TEST(VarlinkClient, ConnectToMissingSocketIsNotFound) {
  auto c = VarlinkClient::connect("/nonexistent-calibd-dir/x.sock");
  ASSERT_FALSE(c);
  EXPECT_EQ(c.error().code, ErrorCode::kNotFound);
}

TEST(VarlinkClient, DefaultSocketIsTheDaemonsRuleThenTheSystemSocket) {
  const char* old = std::getenv("XDG_RUNTIME_DIR");
  const std::string saved = old ? old : "";
  const bool root = ::geteuid() == 0;
  ::setenv("XDG_RUNTIME_DIR", "/nonexistent-run/user/1234", 1);
  EXPECT_EQ(calib::daemon_default_socket_path(),
            root ? "/run/calibd/calibd.sock" : "/nonexistent-run/user/1234/calibd/calibd.sock");
  ::unsetenv("XDG_RUNTIME_DIR");
  const std::string user_path = "/tmp/calibd-" + std::to_string(::geteuid()) + "/calibd.sock";
  EXPECT_EQ(calib::daemon_default_socket_path(), root ? "/run/calibd/calibd.sock" : user_path);
  const auto candidates = calib::client_socket_candidates();
  ASSERT_FALSE(candidates.empty());
  EXPECT_EQ(candidates.front(), calib::daemon_default_socket_path());
  EXPECT_EQ(candidates.back(), "/run/calibd/calibd.sock");
  EXPECT_EQ(candidates.size(), root ? 1U : 2U);
  // The first existing socket, else where this user's daemon would be.
  const std::string chosen = default_socket_path();
  EXPECT_TRUE(chosen == candidates.front() || chosen == candidates.back()) << chosen;
  if (old) ::setenv("XDG_RUNTIME_DIR", saved.c_str(), 1);
}

}  // namespace
}  // namespace calib::calibctl
