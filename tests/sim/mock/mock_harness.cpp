// SPDX-License-Identifier: MIT
// Sim test harness implementation (see mock_harness.hpp).
#include "mock_harness.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <cstring>
#include <fstream>
#include <random>
#include <thread>

namespace calib::mock::test {

using Clock = std::chrono::steady_clock;

TempDir::TempDir() {
  char tmpl[] = "/tmp/calib_mock_sim_XXXXXX";
  const char* p = ::mkdtemp(tmpl);
  path_ = p != nullptr ? p : "/tmp";
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

std::filesystem::path mock_binary() {
  return std::filesystem::path(CALIB_BINARY_DIR) / "mock_device" / "mock_device";
}

MockProcess::MockProcess(std::vector<std::string> args) {
  int pipefd[2];
  if (::pipe2(pipefd, O_CLOEXEC) != 0) return;
  const std::string bin = mock_binary().string();
  std::vector<char*> argv;
  argv.push_back(const_cast<char*>(bin.c_str()));
  for (auto& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  pid_ = ::fork();
  if (pid_ == 0) {
    ::dup2(pipefd[1], STDOUT_FILENO);
    ::execv(bin.c_str(), argv.data());
    ::_exit(127);
  }
  ::close(pipefd[1]);
  stdout_fd_ = pipefd[0];
  ::fcntl(stdout_fd_, F_SETFL, O_NONBLOCK);
}

MockProcess::~MockProcess() {
  if (pid_ > 0 && !status_) stop();
  if (stdout_fd_ >= 0) ::close(stdout_fd_);
}

bool MockProcess::wait_ready(std::chrono::milliseconds timeout) {
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    if (out_.find("ready\n") != std::string::npos) return true;
    pollfd p{stdout_fd_, POLLIN, 0};
    ::poll(&p, 1, 10);
    char buf[512];
    const ssize_t n = ::read(stdout_fd_, buf, sizeof buf);
    if (n > 0) out_.append(buf, static_cast<std::size_t>(n));
    if (n == 0) return out_.find("ready\n") != std::string::npos;  // exited
  }
  return out_.find("ready\n") != std::string::npos;
}

std::optional<int> MockProcess::wait_exit(std::chrono::milliseconds timeout) {
  if (status_) return status_;
  const auto end = Clock::now() + timeout;
  while (Clock::now() < end) {
    int st = 0;
    if (::waitpid(pid_, &st, WNOHANG) == pid_) {
      status_ = WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
      return status_;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return std::nullopt;
}

int MockProcess::stop() {
  if (status_) return *status_;
  ::kill(pid_, SIGTERM);
  if (auto s = wait_exit(std::chrono::seconds(5))) return *s;
  ::kill(pid_, SIGKILL);
  return wait_exit(std::chrono::seconds(5)).value_or(-1);
}

PtyClient::PtyClient(const std::string& path) {
  fd_ = ::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC);
  if (fd_ < 0) return;
  termios tio{};
  ::tcgetattr(fd_, &tio);
  ::cfmakeraw(&tio);
  ::tcsetattr(fd_, TCSANOW, &tio);
}

PtyClient::~PtyClient() {
  close_port();
}

void PtyClient::close_port() {
  if (fd_ >= 0) ::close(fd_);
  fd_ = -1;
}

void PtyClient::send_raw(std::span<const std::uint8_t> bytes) {
  std::size_t done = 0;
  while (done < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
    if (n > 0) {
      done += static_cast<std::size_t>(n);
    } else {
      pollfd p{fd_, POLLOUT, 0};
      ::poll(&p, 1, 100);
    }
  }
}

void PtyClient::send(proto::MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload) {
  proto::EncodedFrame frame{};
  const auto n = proto::encode_frame(type, seq, payload, frame);
  if (n) send_raw(std::span(frame.data(), *n));
}

std::optional<Frame> PtyClient::recv(std::chrono::milliseconds timeout, const std::function<bool(const Frame&)>& pred,
                                     const std::function<void(const Frame&)>& others) {
  const auto end = Clock::now() + timeout;
  for (;;) {
    for (std::size_t i = 0; i < queue_.size(); ++i) {
      if (pred(queue_[i])) {
        Frame f = std::move(queue_[i]);
        queue_.erase(queue_.begin(), queue_.begin() + static_cast<std::ptrdiff_t>(i) + 1);
        return f;
      }
      if (others) others(queue_[i]);
    }
    queue_.clear();
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0) return std::nullopt;
    pollfd p{fd_, POLLIN, 0};
    ::poll(&p, 1, static_cast<int>(std::min<long>(left.count(), 50)));
    std::uint8_t buf[4096];
    const ssize_t n = ::read(fd_, buf, sizeof buf);
    if (n > 0) {
      decoder_.feed(std::span(buf, static_cast<std::size_t>(n)), [&](const proto::FrameView& v) {
        queue_.push_back(Frame{v.header, std::vector<std::uint8_t>(v.payload.begin(), v.payload.end())});
      });
    }
  }
}

std::optional<Frame> PtyClient::request(proto::MsgType type, std::span<const std::uint8_t> payload,
                                        std::chrono::milliseconds timeout) {
  const std::uint16_t seq = seq_++;
  send(type, seq, payload);
  return recv(timeout,
              [&](const Frame& f) { return f.header.type != proto::MsgType::kSamples && f.header.seq == seq; });
}

std::vector<proto::Sample> PtyClient::collect_samples(std::size_t count, std::chrono::milliseconds timeout,
                                                      std::vector<int>* batch_sizes) {
  std::vector<proto::Sample> out;
  const auto end = Clock::now() + timeout;
  while (out.size() < count) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(end - Clock::now());
    if (left.count() <= 0) break;
    auto f = recv(left, [](const Frame& fr) { return fr.header.type == proto::MsgType::kSamples; });
    if (!f) break;
    proto::SampleBatch batch;
    if (!proto::parse_samples(f->payload, batch)) continue;
    if (batch_sizes) batch_sizes->push_back(batch.count);
    for (std::size_t i = 0; i < batch.count; ++i) out.push_back(batch.samples[i]);
  }
  return out;
}

nlohmann::json read_json(const std::filesystem::path& path) {
  std::ifstream in(path);
  return nlohmann::json::parse(in, nullptr, false);
}

nlohmann::json rig_request(const std::string& socket_path, const nlohmann::json& request) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, socket_path.c_str(), sizeof addr.sun_path - 1);
  if (::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    ::close(fd);
    return nlohmann::json();
  }
  const std::string line = request.dump() + "\n";
  ::send(fd, line.data(), line.size(), MSG_NOSIGNAL);
  std::string reply;
  char buf[1024];
  while (reply.find('\n') == std::string::npos) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 2000) <= 0) break;
    const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
    if (n <= 0) break;
    reply.append(buf, static_cast<std::size_t>(n));
  }
  ::close(fd);
  return nlohmann::json::parse(reply.substr(0, reply.find('\n')), nullptr, false);
}

}  // namespace calib::mock::test
