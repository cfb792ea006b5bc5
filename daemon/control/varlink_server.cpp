// SPDX-License-Identifier: MIT
// The varlink server: listening socket setup with its permissions, accept with
// SO_PEERCRED, the admin rule, method routing and the built-in org.varlink.service.
//
// Failures it survives: a stale socket file from a crashed daemon (replaced), a live one
// (refused, kBusy), EMFILE/ENFILE on accept (logged, retried on the next event), handlers
// that throw (io.calibd.InternalError to that caller only), calls for unknown interfaces
// or methods (typed errors), peers whose credentials cannot be read (not admin).
#include "varlink_server.hpp"

#include <fcntl.h>
#include <grp.h>
#include <pwd.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <exception>
#include <filesystem>
#include <vector>

#include "varlink_connection.hpp"

namespace calib::control {
namespace {

constexpr const char* kServiceInterface = "org.varlink.service";
constexpr const char* kServiceIdl = R"(# The Varlink Service Interface is provided by every varlink service. It
# describes the service and the interfaces it implements.
interface org.varlink.service

# Get a list of all the interfaces a service provides and information
# about the implementation.
method GetInfo() -> (
  vendor: string,
  product: string,
  version: string,
  url: string,
  interfaces: []string
)

# Get the description of an interface that is implemented by this service.
method GetInterfaceDescription(interface: string) -> (description: string)

# The requested interface was not found.
error InterfaceNotFound (interface: string)

# The requested method was not found
error MethodNotFound (method: string)

# The interface defines the requested method, but the supplied arguments
# are not supported.
error MethodNotImplemented (method: string)

# One of the passed parameters is invalid.
error InvalidParameter (parameter: string)
)";
constexpr int kListenBacklog = 64;
constexpr std::chrono::milliseconds kAcceptPause{100};

std::string errno_text(const std::string& what) {
  return what + ": " + std::strerror(errno);
}

Result<gid_t> lookup_group(const std::string& name) {
  std::vector<char> buf(16384);
  group gr{};
  group* found = nullptr;
  const int rc = ::getgrnam_r(name.c_str(), &gr, buf.data(), buf.size(), &found);
  if (rc != 0 || found == nullptr) return fail(ErrorCode::kNotFound, "no such group: " + name);
  return found->gr_gid;
}

bool uid_in_group(uid_t uid, gid_t primary_gid, gid_t group) {
  if (primary_gid == group) return true;
  std::vector<char> buf(16384);
  passwd pw{};
  passwd* found = nullptr;
  if (::getpwuid_r(uid, &pw, buf.data(), buf.size(), &found) != 0 || found == nullptr) {
    return false;
  }
  int count = 64;
  std::vector<gid_t> groups(static_cast<std::size_t>(count));
  if (::getgrouplist(found->pw_name, found->pw_gid, groups.data(), &count) < 0) {
    groups.resize(static_cast<std::size_t>(count));
    if (::getgrouplist(found->pw_name, found->pw_gid, groups.data(), &count) < 0) return false;
  }
  groups.resize(static_cast<std::size_t>(count));
  return std::find(groups.begin(), groups.end(), group) != groups.end();
}

// True when something accepts connections on `path`.
bool socket_is_live(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return false;
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  const bool live = ::connect(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) == 0;
  ::close(fd);
  return live;
}

}  // namespace

VarlinkServer::VarlinkServer(runtime::EventLoop& loop, ServerOptions options)
    : loop_(loop), options_(std::move(options)) {
  interfaces_[kServiceInterface] = kServiceIdl;
}

VarlinkServer::~VarlinkServer() {
  stop();
}

void VarlinkServer::add_interface(std::string name, std::string idl_text) {
  interfaces_[std::move(name)] = std::move(idl_text);
}

void VarlinkServer::add_method(std::string fq_method, Handler handler, bool admin) {
  methods_[std::move(fq_method)] = Method{std::move(handler), admin};
}

Result<void> VarlinkServer::start() {
  if (listen_fd_ >= 0) return fail(ErrorCode::kState, "varlink server already started");
  if (options_.inherited_listen_fd >= 0) return adopt_listen_socket(options_.inherited_listen_fd);
  const std::string& path = options_.socket_path;
  if (path.empty()) return fail(ErrorCode::kInvalidArgument, "socket path is empty");
  if (path.size() >= sizeof(sockaddr_un{}.sun_path)) {
    return fail(ErrorCode::kInvalidArgument, "socket path too long: " + path);
  }
  gid_t socket_gid = static_cast<gid_t>(-1);
  if (!options_.socket_group.empty()) {
    auto gid = lookup_group(options_.socket_group);
    if (!gid) return std::unexpected(gid.error());
    socket_gid = *gid;
  }

  namespace fs = std::filesystem;
  const fs::path dir = fs::path(path).parent_path();
  std::error_code ec;
  if (!dir.empty() && !fs::exists(dir, ec)) {
    fs::create_directories(dir, ec);
    if (ec) return fail(ErrorCode::kIo, "create " + dir.string() + ": " + ec.message());
    if (::chmod(dir.c_str(), 0750) != 0) return fail(ErrorCode::kIo, errno_text("chmod dir"));
    if (socket_gid != static_cast<gid_t>(-1) && ::chown(dir.c_str(), static_cast<uid_t>(-1), socket_gid) != 0) {
      return fail(ErrorCode::kIo, errno_text("chown dir"));
    }
  }

  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      return fail(ErrorCode::kBusy, path + " exists and is not a socket");
    }
    if (socket_is_live(path)) return fail(ErrorCode::kBusy, "a daemon already listens on " + path);
    ::unlink(path.c_str());
  }

  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return fail(ErrorCode::kIo, errno_text("socket"));
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0) {
    auto err = fail(ErrorCode::kIo, errno_text("bind " + path));
    ::close(fd);
    return err;
  }
  created_socket_ = true;
  if (::chmod(path.c_str(), 0660) != 0 ||
      (socket_gid != static_cast<gid_t>(-1) && ::chown(path.c_str(), static_cast<uid_t>(-1), socket_gid) != 0)) {
    auto err = fail(ErrorCode::kIo, errno_text("chmod/chown " + path));
    ::close(fd);
    ::unlink(path.c_str());
    created_socket_ = false;
    return err;
  }
  if (::listen(fd, kListenBacklog) != 0) {
    auto err = fail(ErrorCode::kIo, errno_text("listen"));
    ::close(fd);
    ::unlink(path.c_str());
    created_socket_ = false;
    return err;
  }
  listen_fd_ = fd;
  if (auto added = loop_.add_fd(listen_fd_, EPOLLIN, [this](std::uint32_t) { on_accept(); }); !added) {
    stop();
    return std::unexpected(added.error());
  }
  return {};
}

Result<void> VarlinkServer::adopt_listen_socket(int fd) {
  const int flags = ::fcntl(fd, F_GETFL);
  if (flags < 0 || ::fcntl(fd, F_SETFL, flags | O_NONBLOCK) != 0 || ::fcntl(fd, F_SETFD, FD_CLOEXEC) != 0) {
    return fail(ErrorCode::kIo, errno_text("passed socket"));
  }
  listen_fd_ = fd;
  if (auto added = loop_.add_fd(listen_fd_, EPOLLIN, [this](std::uint32_t) { on_accept(); }); !added) {
    stop();
    return std::unexpected(added.error());
  }
  return {};
}

void VarlinkServer::stop() {
  // Copy: Connection::close() erases itself from the map.
  auto connections = connections_;
  stopping_ = true;
  for (auto& [id, conn] : connections) conn->close();
  stopping_ = false;
  connections_.clear();
  if (accept_pause_timer_ != 0) {
    loop_.cancel_timer(accept_pause_timer_);
    accept_pause_timer_ = 0;
  }
  if (listen_fd_ >= 0) {
    loop_.remove_fd(listen_fd_);
    ::close(listen_fd_);
    listen_fd_ = -1;
  }
  if (created_socket_) {
    ::unlink(options_.socket_path.c_str());
    created_socket_ = false;
  }
}

bool VarlinkServer::peer_is_admin(const PeerCredentials& peer) const {
  if (peer.uid == 0 && options_.root_is_admin) return true;
  if (std::find(options_.admin_uids.begin(), options_.admin_uids.end(), peer.uid) != options_.admin_uids.end()) {
    return true;
  }
  if (!options_.admin_group.empty()) {
    auto gid = lookup_group(options_.admin_group);
    if (gid && uid_in_group(peer.uid, peer.gid, *gid)) return true;
  }
  return false;
}

void VarlinkServer::on_accept() {
  while (listen_fd_ >= 0) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR) continue;
      if (errno == EMFILE || errno == ENFILE) {
        // Out of descriptors: the pending connection stays readable, so a level-triggered
        // listen fd would spin. Stop listening briefly instead.
        std::fprintf(stderr, "calibd: accept: %s; pausing accepts\n", std::strerror(errno));
        pause_accepting();
      } else if (errno != EAGAIN && errno != EWOULDBLOCK) {
        std::fprintf(stderr, "calibd: accept: %s\n", std::strerror(errno));
      }
      return;
    }
    PeerCredentials peer{};
    bool known_peer = false;
    ucred cred{};
    socklen_t len = sizeof cred;
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0 && len == sizeof cred) {
      peer = PeerCredentials{cred.pid, cred.uid, cred.gid};
      known_peer = true;
    }
    const std::uint64_t id = next_client_id_++;
    auto conn = std::make_shared<Connection>(*this, loop_, fd, id, peer, known_peer && peer_is_admin(peer));
    if (auto attached = conn->attach(); !attached) {
      std::fprintf(stderr, "calibd: %s\n", attached.error().message.c_str());
      continue;  // ~Connection closes fd
    }
    connections_[id] = std::move(conn);
    ++stats_.connections_accepted;
  }
}

void VarlinkServer::pause_accepting() {
  if (listen_fd_ < 0) return;
  loop_.remove_fd(listen_fd_);
  auto timer = loop_.add_timer(kAcceptPause, [this] {
    accept_pause_timer_ = 0;
    if (listen_fd_ >= 0) (void)loop_.add_fd(listen_fd_, EPOLLIN, [this](std::uint32_t) { on_accept(); });
  });
  accept_pause_timer_ = timer ? *timer : 0;
}

void VarlinkServer::on_client_closed(std::function<void(std::uint64_t)> callback) {
  on_client_closed_ = std::move(callback);
}

void VarlinkServer::connection_closed(std::uint64_t client_id) {
  connections_.erase(client_id);
  if (on_client_closed_ && !stopping_) on_client_closed_(client_id);
}

void VarlinkServer::dispatch(VarlinkCall call, std::shared_ptr<VarlinkReply> reply) {
  ++stats_.calls_dispatched;
  const std::string& fq = call.method;
  const auto dot = fq.rfind('.');
  const std::string iface = dot == std::string::npos ? std::string() : fq.substr(0, dot);
  if (iface == kServiceInterface) {
    service_call(call, reply);
    return;
  }
  auto it = methods_.find(fq);
  if (it == methods_.end()) {
    if (iface.empty() || !interfaces_.contains(iface)) {
      reply->error(kErrInterfaceNotFound, {{"interface", iface}});
    } else {
      reply->error(kErrMethodNotFound, {{"method", fq}});
    }
    return;
  }
  if (it->second.admin && !call.peer_is_admin) {
    reply->error(kErrPermissionDenied, {{"method", fq}, {"uid", call.peer.uid}});
    return;
  }
  // Copy the handler: it may register or replace methods while it runs.
  Handler handler = it->second.handler;
  try {
    handler(call, reply);
  } catch (const std::exception& e) {
    if (reply->open()) reply->error("io.calibd.InternalError", {{"message", e.what()}});
  } catch (...) {
    if (reply->open()) reply->error("io.calibd.InternalError", {{"message", "unknown exception"}});
  }
}

void VarlinkServer::service_call(const VarlinkCall& call, const std::shared_ptr<VarlinkReply>& reply) {
  if (call.method == "org.varlink.service.GetInfo") {
    nlohmann::json names = nlohmann::json::array();
    for (const auto& [name, text] : interfaces_) names.push_back(name);
    reply->reply({{"vendor", options_.vendor},
                  {"product", options_.product},
                  {"version", options_.version},
                  {"url", options_.url},
                  {"interfaces", std::move(names)}});
    return;
  }
  if (call.method == "org.varlink.service.GetInterfaceDescription") {
    auto p = call.parameters.find("interface");
    if (p == call.parameters.end() || !p->is_string()) {
      reply->invalid_parameter("interface");
      return;
    }
    auto it = interfaces_.find(p->get<std::string>());
    if (it == interfaces_.end()) {
      reply->error(kErrInterfaceNotFound, {{"interface", *p}});
      return;
    }
    reply->reply({{"description", it->second}});
    return;
  }
  reply->error(kErrMethodNotFound, {{"method", call.method}});
}

}  // namespace calib::control
