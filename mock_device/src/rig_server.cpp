// SPDX-License-Identifier: MIT
// Rig control socket server and request handler (see rig_server.hpp).
#include "rig_server.hpp"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>

#include "calib/errno_text.hpp"

namespace calib::mock {
namespace {

constexpr std::size_t kMaxLine = 4096;

nlohmann::json error_reply(const std::string& msg) {
  return {{"ok", false}, {"error", msg}};
}

nlohmann::json vec(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

bool get_number(const nlohmann::json& req, const char* key, double& out, std::string& err) {
  if (!req.contains(key)) return true;
  if (!req[key].is_number()) {
    err = std::string("\"") + key + "\" must be a number";
    return false;
  }
  out = req[key].get<double>();
  if (!std::isfinite(out)) {
    err = std::string("\"") + key + "\" must be finite";
    return false;
  }
  return true;
}

}  // namespace

nlohmann::json handle_rig_request(Rig& rig, double t_s, std::string_view line) {
  const nlohmann::json req = nlohmann::json::parse(line, nullptr, false);
  if (req.is_discarded() || !req.is_object()) return error_reply("request is not a JSON object");
  if (!req.contains("cmd") || !req["cmd"].is_string()) return error_reply("missing \"cmd\" string");
  const std::string cmd = req["cmd"].get<std::string>();
  std::string err;
  if (cmd == "status") {
    const RigStatus st = rig.status(t_s);
    return {{"ok", true},
            {"settled", st.settled},
            {"moving", st.moving},
            {"gravity", vec(st.gravity)},
            {"actual_gravity", vec(st.actual_gravity)},
            {"g_mps2", rig.g_mps2()},
            {"tremor_mps2", st.tremor_mps2},
            {"tilt_error_deg", st.tilt_error_deg}};
  }
  if (cmd == "move") {
    Eigen::Vector3d gravity;
    if (req.contains("pose")) {
      if (!req["pose"].is_string()) return error_reply("\"pose\" must be a string");
      auto g = pose_gravity(req["pose"].get<std::string>());
      if (!g) return error_reply(g.error().message);
      gravity = *g;
    } else if (req.contains("gravity")) {
      const auto& g = req["gravity"];
      if (!g.is_array() || g.size() != 3 || !g[0].is_number() || !g[1].is_number() || !g[2].is_number()) {
        return error_reply("\"gravity\" must be an array of 3 numbers");
      }
      gravity = {g[0].get<double>(), g[1].get<double>(), g[2].get<double>()};
    } else {
      return error_reply("move needs \"pose\" or \"gravity\"");
    }
    double duration_s = 1.0;
    double tremor = 0.0;
    if (!get_number(req, "duration_s", duration_s, err) || !get_number(req, "tremor_mps2", tremor, err)) {
      return error_reply(err);
    }
    auto r = rig.move(t_s, gravity, duration_s, tremor);
    if (!r) return error_reply(r.error().message);
    const RigStatus st = rig.status(t_s);
    return {{"ok", true}, {"settled", st.settled}, {"moving", st.moving}, {"gravity", vec(st.gravity)}};
  }
  if (cmd == "set") {
    double tilt = -1.0;
    double tremor = -1.0;
    if (!get_number(req, "tilt_error_deg", tilt, err) || !get_number(req, "tremor_mps2", tremor, err)) {
      return error_reply(err);
    }
    if (req.contains("tilt_error_deg")) {
      if (tilt < 0.0 || tilt > 45.0) return error_reply("tilt_error_deg must be in [0, 45]");
      rig.set_tilt_error_deg(tilt);
    }
    if (req.contains("tremor_mps2")) {
      if (tremor < 0.0 || tremor > 50.0) return error_reply("tremor_mps2 must be in [0, 50]");
      rig.set_tremor_mps2(tremor);
    }
    const RigStatus st = rig.status(t_s);
    return {{"ok", true}, {"tilt_error_deg", st.tilt_error_deg}, {"tremor_mps2", st.tremor_mps2}};
  }
  return error_reply("unknown cmd \"" + cmd + "\"");
}

Result<std::unique_ptr<RigServer>> RigServer::listen(const std::filesystem::path& path) {
  std::unique_ptr<RigServer> s(new RigServer());
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.string().size() >= sizeof addr.sun_path)
    return fail(ErrorCode::kInvalidArgument, "rig socket path too long");
  std::strncpy(addr.sun_path, path.c_str(), sizeof addr.sun_path - 1);
  s->listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (s->listen_fd_ < 0) return fail(ErrorCode::kIo, std::string("socket: ") + calib::errno_message(errno));
  std::error_code ec;
  if (std::filesystem::is_socket(path, ec)) std::filesystem::remove(path, ec);  // stale socket
  if (::bind(s->listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    return fail(ErrorCode::kIo, "bind " + path.string() + ": " + calib::errno_message(errno));
  }
  s->path_ = path;
  if (::listen(s->listen_fd_, 16) != 0)
    return fail(ErrorCode::kIo, std::string("listen: ") + calib::errno_message(errno));
  return s;
}

RigServer::~RigServer() {
  for (auto& c : clients_) ::close(c.fd);
  if (listen_fd_ >= 0) ::close(listen_fd_);
  if (!path_.empty()) {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }
}

std::vector<int> RigServer::fds() const {
  std::vector<int> out{listen_fd_};
  for (const auto& c : clients_) out.push_back(c.fd);
  return out;
}

void RigServer::accept_clients() {
  for (;;) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;
    if (clients_.size() >= 32) {
      ::close(fd);
      continue;
    }
    clients_.push_back(Client{fd, {}, false});
  }
}

void RigServer::serve(Client& c, Rig& rig, double t_s) {
  char buf[2048];
  for (;;) {
    const ssize_t n = ::recv(c.fd, buf, sizeof buf, 0);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      ::close(c.fd);
      c.fd = -1;
      return;
    }
    if (n < 0) break;
    c.buf.append(buf, static_cast<std::size_t>(n));
  }
  std::string replies;
  std::size_t start = 0;
  for (;;) {
    const std::size_t nl = c.buf.find('\n', start);
    if (nl == std::string::npos) break;
    std::string_view line(c.buf.data() + start, nl - start);
    if (c.overflow) {
      replies += error_reply("request line longer than 4096 bytes").dump() + "\n";
      c.overflow = false;
    } else if (!line.empty() && line != "\r") {
      replies += handle_rig_request(rig, t_s, line).dump() + "\n";
    }
    start = nl + 1;
  }
  c.buf.erase(0, start);
  if (c.buf.size() > kMaxLine) {
    c.buf.clear();
    c.overflow = true;
  }
  if (!replies.empty()) {
    const ssize_t n = ::send(c.fd, replies.data(), replies.size(), MSG_NOSIGNAL);
    if (n != static_cast<ssize_t>(replies.size())) {  // not reading: drop, never wait
      ::close(c.fd);
      c.fd = -1;
    }
  }
}

void RigServer::on_readable(int fd, Rig& rig, double t_s) {
  if (fd == listen_fd_) {
    accept_clients();
    return;
  }
  for (auto& c : clients_) {
    if (c.fd == fd) serve(c, rig, t_s);
  }
  std::erase_if(clients_, [](const Client& c) { return c.fd < 0; });
}

}  // namespace calib::mock
