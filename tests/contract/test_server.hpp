// SPDX-License-Identifier: MIT
// Test harness for the contract tests: an EventLoop on its own thread serving a
// VarlinkServer with the real io.calibd interface text plus a small test interface
// (test.echo) whose methods exercise the server's framing, ordering and streaming.
#pragma once

#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <chrono>
#include <cstring>
#include <filesystem>
#include <functional>
#include <future>
#include <memory>
#include <random>
#include <string>
#include <thread>

#include "calib/client/varlink_client.hpp"
#include "calib/runtime/event_loop.hpp"
#include "varlink_idl.hpp"
#include "varlink_server.hpp"

namespace calib::contract {

using nlohmann::json;

inline std::filesystem::path make_temp_dir() {
  std::string templ = (std::filesystem::temp_directory_path() / "calibd-contract-XXXXXX").string();
  char* dir = ::mkdtemp(templ.data());
  if (dir == nullptr) throw std::runtime_error("mkdtemp failed");
  return dir;
}

class TestServer {
 public:
  explicit TestServer(control::ServerOptions options = {}) : dir_(make_temp_dir()) {
    // The server creates the socket's own directory (0750) inside the temp dir.
    options.socket_path = (dir_ / "run" / "calibd.sock").string();
    server_ = std::make_unique<control::VarlinkServer>(loop_, std::move(options));
    server_->add_interface(std::string(control::kCalibdInterfaceName), std::string(control::calibd_interface_idl()));
    server_->add_interface("test.echo", "interface test.echo\nmethod Echo(value: ?object) -> ()\n");
    register_test_methods();
  }

  ~TestServer() {
    stop();
    std::filesystem::remove_all(dir_);
  }

  Result<void> start() {
    auto ok = server_->start();
    if (!ok) return ok;
    thread_ = std::thread([this] { (void)loop_.run(); });
    return {};
  }

  void stop() {
    if (thread_.joinable()) {
      loop_.stop();
      thread_.join();
    }
    server_.reset();
  }

  // Runs fn on the loop thread and waits for it (server state is loop-thread only).
  template <typename Fn>
  auto on_loop(Fn fn) -> decltype(fn()) {
    std::packaged_task<decltype(fn())()> task(std::move(fn));
    auto fut = task.get_future();
    loop_.post([&task] { task(); });
    return fut.get();
  }

  std::string socket_path() const { return server_->options().socket_path; }
  control::VarlinkServer& server() { return *server_; }
  runtime::EventLoop& loop() { return loop_; }
  const std::filesystem::path& dir() const { return dir_; }

  calibctl::VarlinkClient connect() {
    auto c = calibctl::VarlinkClient::connect(socket_path());
    if (!c) throw std::runtime_error(c.error().message);
    return std::move(*c);
  }

 private:
  void register_test_methods() {
    using control::VarlinkCall;
    using control::VarlinkReply;
    server_->add_method("test.echo.Echo", [](const VarlinkCall& call, std::shared_ptr<VarlinkReply> r) {
      r->reply({{"value", call.parameters.value("value", json())},
                {"uid", call.peer.uid},
                {"admin", call.role == control::Role::kAdmin},
                {"role", control::role_name(call.role)}});
    });
    server_->add_method(
        "test.echo.Admin",
        [](const VarlinkCall&, std::shared_ptr<VarlinkReply> r) {
          r->reply({{"done", true}});
        },
        control::Role::kAdmin);
    server_->add_method(
        "test.echo.Operate",
        [](const VarlinkCall&, std::shared_ptr<VarlinkReply> r) {
          r->reply({{"done", true}});
        },
        control::Role::kOperator);
    server_->add_method("test.echo.Throw", [](const VarlinkCall&, std::shared_ptr<VarlinkReply>) {
      throw std::runtime_error("handler bug");
    });
    // Replies after delay_ms, from a timer (an asynchronous answer).
    server_->add_method("test.echo.Slow", [this](const VarlinkCall& call, std::shared_ptr<VarlinkReply> r) {
      const int delay_ms = call.parameters.value("delay_ms", 10);
      json value = call.parameters.value("value", json());
      (void)loop_.add_timer(std::chrono::milliseconds(delay_ms), [r, value] { r->reply({{"value", value}}); });
    });
    // Answers from another thread: the reply must be forwarded to the loop thread.
    server_->add_method("test.echo.Thread", [](const VarlinkCall& call, std::shared_ptr<VarlinkReply> r) {
      json value = call.parameters.value("value", json());
      std::thread([r, value] {
        std::this_thread::sleep_for(std::chrono::milliseconds(5));
        r->reply({{"value", value}});
      }).detach();
    });
    // count replies, one per timer tick; continues on all but the last when "more".
    server_->add_method("test.echo.Stream", [this](const VarlinkCall& call, std::shared_ptr<VarlinkReply> r) {
      const int count = call.parameters.value("count", 3);
      auto sent = std::make_shared<int>(0);
      auto id = std::make_shared<runtime::TimerId>(0);
      auto t = loop_.add_timer(
          std::chrono::milliseconds(2),
          [this, r, count, sent, id] {
            ++*sent;
            const bool last = *sent >= count || !r->more();
            r->reply({{"index", *sent - 1}}, !last);
            if (last) loop_.cancel_timer(*id);
          },
          /*repeat=*/true);
      if (t) *id = *t;
    });
    // Streams ~64 KiB events every millisecond until the client goes away.
    server_->add_method("test.echo.Flood", [this](const VarlinkCall&, std::shared_ptr<VarlinkReply> r) {
      auto id = std::make_shared<runtime::TimerId>(0);
      const std::string blob(64 * 1024, 'x');
      auto t = loop_.add_timer(
          std::chrono::milliseconds(1),
          [r, blob] {
            if (r->open()) r->reply({{"blob", blob}}, true);
          },
          /*repeat=*/true);
      if (t) *id = *t;
      r->on_close([this, id] {
        loop_.cancel_timer(*id);
        ++flood_closed_;
      });
    });
  }

 public:
  std::atomic<int> flood_closed_{0};

 private:
  std::filesystem::path dir_;
  runtime::EventLoop loop_;
  std::unique_ptr<control::VarlinkServer> server_;
  std::thread thread_;
};

// A raw socket for sending malformed bytes.
class RawSocket {
 public:
  explicit RawSocket(const std::string& path) {
    fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    if (::connect(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
      throw std::runtime_error("connect failed");
    }
    timeval tv{2, 0};
    ::setsockopt(fd_, SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  }
  ~RawSocket() {
    if (fd_ >= 0) ::close(fd_);
  }
  void write_all(std::string_view bytes) {
    std::size_t off = 0;
    while (off < bytes.size()) {
      const ssize_t n = ::send(fd_, bytes.data() + off, bytes.size() - off, MSG_NOSIGNAL);
      if (n <= 0) return;  // the server may close mid-write: that is a valid outcome
      off += static_cast<std::size_t>(n);
    }
  }
  // Everything until EOF or the 2 s receive timeout. `eof` tells which.
  std::string read_until_eof(bool& eof) {
    std::string out;
    char buf[4096];
    for (;;) {
      const ssize_t n = ::recv(fd_, buf, sizeof buf, 0);
      if (n > 0) {
        out.append(buf, static_cast<std::size_t>(n));
        continue;
      }
      eof = (n == 0) || (n < 0 && errno == ECONNRESET);
      return out;
    }
  }
  void shutdown_write() { ::shutdown(fd_, SHUT_WR); }
  int fd() const { return fd_; }

 private:
  int fd_ = -1;
};

}  // namespace calib::contract
