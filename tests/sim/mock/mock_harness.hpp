// SPDX-License-Identifier: MIT
// Test harness for sim tests against the real mock_device binary: a private temp dir,
// a child process (started with arguments, "ready" awaited on its stdout, SIGTERM on
// destruction), and a raw-mode pty client speaking only the wire protocol.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "calib/proto/wire.hpp"

namespace calib::mock::test {

class TempDir {
 public:
  TempDir();
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::string operator/(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

std::filesystem::path mock_binary();

class MockProcess {
 public:
  explicit MockProcess(std::vector<std::string> args);
  ~MockProcess();
  MockProcess(const MockProcess&) = delete;
  MockProcess& operator=(const MockProcess&) = delete;

  // Waits for the "ready" line; false on timeout or early exit.
  bool wait_ready(std::chrono::milliseconds timeout);
  // Waits for the process to exit; its exit status, or nullopt on timeout.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout);
  // SIGTERM and reap; returns the exit status.
  int stop();
  pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int stdout_fd_ = -1;
  std::string out_;
  std::optional<int> status_;
};

struct Frame {
  proto::FrameHeader header;
  std::vector<std::uint8_t> payload;
};

class PtyClient {
 public:
  explicit PtyClient(const std::string& path);
  ~PtyClient();
  bool ok() const { return fd_ >= 0; }
  void close_port();
  void send(proto::MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload = {});
  void send_raw(std::span<const std::uint8_t> bytes);
  // Next frame matching pred within timeout (others are passed to `others` if given).
  std::optional<Frame> recv(std::chrono::milliseconds timeout, const std::function<bool(const Frame&)>& pred,
                            const std::function<void(const Frame&)>& others = {});
  // Request → the reply carrying the same seq (samples in between are skipped).
  std::optional<Frame> request(proto::MsgType type, std::span<const std::uint8_t> payload = {},
                               std::chrono::milliseconds timeout = std::chrono::milliseconds(2000));
  // Collects samples until `count` samples arrived or timeout.
  std::vector<proto::Sample> collect_samples(std::size_t count, std::chrono::milliseconds timeout,
                                             std::vector<int>* batch_sizes = nullptr);

 private:
  int fd_ = -1;
  std::uint16_t seq_ = 100;
  proto::FrameDecoder decoder_;
  std::vector<Frame> queue_;
};

nlohmann::json read_json(const std::filesystem::path& path);

// Rig socket client: sends one request line, returns the reply object.
nlohmann::json rig_request(const std::string& socket_path, const nlohmann::json& request);

}  // namespace calib::mock::test
