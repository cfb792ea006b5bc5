// SPDX-License-Identifier: MIT
// The varlink server: listening socket setup with its permissions, accept with
// SO_PEERCRED, the role rule, method routing and the built-in org.varlink.service.
//
// Failures it survives: a stale socket file from a crashed daemon (replaced), a live one
// (refused, kBusy), EMFILE/ENFILE on accept (logged, retried on the next event), handlers
// that throw (io.calibd.InternalError to that caller only), calls for unknown interfaces
// or methods (typed errors), peers whose credentials cannot be read (no role).
#include "varlink_server.hpp"

#include <fcntl.h>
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

#include "calib/errno_text.hpp"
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
  return what + ": " + calib::errno_message(errno);
}

Result<gid_t> lookup_group(const std::string& name) {
  auto gid = group_id(name);
  if (!gid) return fail(ErrorCode::kNotFound, "no such group: " + name);
  return *gid;
}

// The directory's mode for a socket of `socket_mode`: search and read for whoever may connect.
mode_t directory_mode(mode_t socket_mode) {
  mode_t mode = 0700;
  if ((socket_mode & 0060) != 0) mode |= 0050;
  if ((socket_mode & 0006) != 0) mode |= 0005;
  return mode;
}

// "a member of calibd-admins" or "a member of calibd-admins or calibd-operators"; the groups
// that do not exist are named as such, so the operator sees a missing group at once.
std::string members_of(const std::vector<std::string>& groups) {
  std::string out;
  for (const auto& g : groups) {
    if (g.empty()) continue;
    if (!out.empty()) out += " or ";
    out += "'" + g + "'" + (group_id(g) ? "" : " (no such group)");
  }
  return out.empty() ? out : "a member of " + out;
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

void VarlinkServer::add_method(std::string fq_method, Handler handler, Role required) {
  methods_[std::move(fq_method)] = Method{std::move(handler), required};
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
    if (::chmod(dir.c_str(), directory_mode(options_.socket_mode)) != 0)
      return fail(ErrorCode::kIo, errno_text("chmod dir"));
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
  if (::chmod(path.c_str(), options_.socket_mode & 0777) != 0 ||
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

AccessRules VarlinkServer::access_rules() const {
  AccessRules rules;
  rules.root_is_admin = options_.root_is_admin;
  rules.admin_uids = options_.admin_uids;
  if (!options_.admin_group.empty()) rules.admin_gid = group_id(options_.admin_group);
  rules.everyone_is_operator = options_.operator_group.empty();
  if (!rules.everyone_is_operator) rules.operator_gid = group_id(options_.operator_group);
  return rules;
}

nlohmann::json VarlinkServer::permission_denied(const VarlinkCall& call, const std::string& what, Role needed) const {
  std::string who = "uid " + std::to_string(call.peer.uid);
  if (!call.peer_user.empty()) who += " (" + call.peer_user + ")";
  std::string may;
  if (needed == Role::kAdmin) {
    may = std::string("admin rights: ") + (options_.root_is_admin ? "root, " : "") +
          "the daemon's own user or a configured admin uid";
    if (const auto m = members_of({options_.admin_group}); !m.empty()) may += ", or " + m;
  } else {
    may = "operator rights: " + members_of({options_.operator_group, options_.admin_group});
    if (may.ends_with(": ")) may += "an admin";
  }
  const std::string has = call.role == Role::kOperator ? "is an operator" : "has neither role";
  return {{"method", call.method},
          {"uid", call.peer.uid},
          {"required", role_name(needed)},
          {"role", role_name(call.role)},
          {"reason", what + " needs " + may + "; " + who + " " + has + " (docs/access.md)"}};
}

void VarlinkServer::on_accept() {
  while (listen_fd_ >= 0) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) {
      if (errno == EINTR) continue;
      if (errno == EMFILE || errno == ENFILE) {
        // Out of descriptors: the pending connection stays readable, so a level-triggered
        // listen fd would spin. Stop listening briefly instead.
        std::fprintf(stderr, "calibd: accept: %s; pausing accepts\n", calib::errno_message(errno).c_str());
        pause_accepting();
      } else if (errno != EAGAIN && errno != EWOULDBLOCK) {
        std::fprintf(stderr, "calibd: accept: %s\n", calib::errno_message(errno).c_str());
      }
      return;
    }
    PeerCredentials peer{};
    Role role = Role::kNone;  // a peer whose credentials cannot be read has no role
    PeerIdentity identity;
    ucred cred{};
    socklen_t len = sizeof cred;
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0 && len == sizeof cred) {
      peer = PeerCredentials{cred.pid, cred.uid, cred.gid};
      identity = resolve_peer(cred.uid, cred.gid);
      role = decide_role(access_rules(), cred.uid, identity.groups);
    }
    const std::uint64_t id = next_client_id_++;
    auto conn = std::make_shared<Connection>(*this, loop_, fd, id, peer, role, std::move(identity.user));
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
  if (call.role < it->second.required) {
    reply->error(kErrPermissionDenied, permission_denied(call, fq.substr(dot + 1), it->second.required));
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
