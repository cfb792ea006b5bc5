// SPDX-License-Identifier: MIT
// The varlink server of calibd: NUL-terminated JSON calls over a Unix stream socket,
// dispatched to handlers on the event-loop thread, with the org.varlink.service
// introspection interface built in.
//
// API note
//   VarlinkServer server(loop, ServerOptions{.socket_path = "/run/calibd/calibd.sock"});
//   server.add_interface("io.calibd", idl_text);            // served by GetInterfaceDescription
//   server.add_method("io.calibd.ListDevices", [](const VarlinkCall& call,
//                                                 std::shared_ptr<VarlinkReply> reply) {
//     reply->reply({{"devices", nlohmann::json::array()}});   // final reply
//   });
//   server.add_method("io.calibd.WriteCalibration", handler, Role::kAdmin);
//   if (auto ok = server.start(); !ok) { ... }               // binds and listens
//
// Handlers run on the event-loop thread. A handler may answer at once or keep the
// shared_ptr<VarlinkReply> and answer later (from the loop thread; calls from another
// thread are forwarded with EventLoop::post). For a call with "more": true, send
// reply(params, /*continues=*/true) any number of times and finish with continues=false
// or error(). Replies of "oneway" calls are discarded. Calls pipelined on one connection
// are dispatched one after another, so their replies come back in order: the next call is
// handed to its handler once the previous one has sent its final reply (or was oneway).
//
// Security (docs/access.md): the socket gets socket_mode (default 0660) and its directory, when
// the server creates it, the same read/search bits (0750 for 0660, 0755 for 0666), both
// chowned to `socket_group` when set. On accept SO_PEERCRED is read and the peer's role is
// decided once (peer_access.hpp: root when root_is_admin, admin_uids and admin_group are
// admins; operator_group members operators; empty operator_group: everyone who can connect).
// A method registered with a required role is refused with io.calibd.PermissionDenied
// {method, uid, required, role, reason} to a peer below it; org.varlink.service is open.
//
// Limits: a message (or an unterminated prefix) over max_message_bytes gets
// io.calibd.MessageTooLarge and the connection is closed; malformed JSON, a non-object
// or a call without "method" gets io.calibd.ProtocolError and is closed; a client whose
// unsent output exceeds max_queued_bytes_per_client is dropped (its pending replies are
// discarded, the server never blocks on it).
#pragma once

#include <sys/types.h>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "calib/runtime/event_loop.hpp"
#include "peer_access.hpp"

namespace calib::control {

// Error names used by the server itself (the interface file documents them).
inline constexpr const char* kErrMethodNotFound = "org.varlink.service.MethodNotFound";
inline constexpr const char* kErrInterfaceNotFound = "org.varlink.service.InterfaceNotFound";
inline constexpr const char* kErrInvalidParameter = "org.varlink.service.InvalidParameter";
inline constexpr const char* kErrPermissionDenied = "io.calibd.PermissionDenied";
inline constexpr const char* kErrMessageTooLarge = "io.calibd.MessageTooLarge";
inline constexpr const char* kErrProtocolError = "io.calibd.ProtocolError";

struct PeerCredentials {
  pid_t pid = 0;
  uid_t uid = 0;
  gid_t gid = 0;
};

struct VarlinkCall {
  std::string method;         // fully qualified, e.g. "io.calibd.StartSession"
  nlohmann::json parameters;  // always an object (empty when the call had none)
  bool more = false;
  bool oneway = false;
  PeerCredentials peer{};
  std::uint64_t client_id = 0;  // unique per connection for the server's lifetime
  Role role = Role::kNone;      // the role rule above, decided on accept
  std::string peer_user;        // the peer's passwd name (empty without an entry)
};

class Connection;

class VarlinkReply : public std::enable_shared_from_this<VarlinkReply> {
 public:
  VarlinkReply(runtime::EventLoop& loop, std::weak_ptr<Connection> connection, bool more, bool oneway,
               std::uint64_t client_id);
  VarlinkReply(const VarlinkReply&) = delete;
  VarlinkReply& operator=(const VarlinkReply&) = delete;

  // Sends {"parameters": params} (+ "continues": true). continues=true is only valid for a
  // call with "more"; without "more" it is sent as a final reply. After the final reply or
  // an error the reply is closed and further calls are ignored.
  void reply(nlohmann::json params, bool continues = false);
  void error(std::string fq_error, nlohmann::json params = nlohmann::json::object());
  // Shorthand for org.varlink.service.InvalidParameter {"parameter": name}.
  void invalid_parameter(std::string parameter_name);

  // True while the connection is up and no final reply has been sent.
  bool open() const;
  bool more() const noexcept { return more_; }
  std::uint64_t client_id() const noexcept { return client_id_; }

  // Called once (on the loop thread) when the connection closes before the final reply,
  // e.g. a subscriber went away; use it to drop subscriptions. Runs at once if already
  // closed.
  void on_close(std::function<void()> callback);

 private:
  friend class Connection;
  void send(nlohmann::json message, bool final_reply);
  void connection_closed();

  runtime::EventLoop& loop_;
  std::weak_ptr<Connection> connection_;
  bool more_;
  bool oneway_;
  std::uint64_t client_id_;
  bool finished_ = false;
  std::function<void()> on_close_;
};

using Handler = std::function<void(const VarlinkCall&, std::shared_ptr<VarlinkReply>)>;

struct ServerOptions {
  std::string socket_path;
  // A listening socket handed over by the service manager (systemd socket activation); when
  // set, start() serves it instead of creating socket_path, and stop() leaves the file alone.
  int inherited_listen_fd = -1;
  std::string socket_group;   // group name for dir + socket; empty: unchanged
  mode_t socket_mode = 0660;  // the socket file's mode; the directory gets its r bits as r-x
  std::vector<uid_t> admin_uids;
  std::string admin_group;     // members are admin; empty: none
  std::string operator_group;  // members are operators; empty: every peer that can connect
  bool root_is_admin = true;
  std::size_t max_message_bytes = 1u << 20;            // one call, without the NUL
  std::size_t max_queued_bytes_per_client = 4u << 20;  // unsent output before a drop
  std::size_t max_pipelined_calls = 64;                // parsed, not yet dispatched; then stop reading
  // org.varlink.service.GetInfo
  std::string vendor = "calibd";
  std::string product = "calibd";
  std::string version = "0.1.0";
  std::string url = "https://varlink.org";
};

struct ServerStats {
  std::uint64_t connections_accepted = 0;
  std::uint64_t clients_dropped_slow = 0;  // output queue over the limit
  std::uint64_t protocol_errors = 0;       // malformed / oversize messages
  std::uint64_t calls_dispatched = 0;
};

class VarlinkServer {
 public:
  VarlinkServer(runtime::EventLoop& loop, ServerOptions options);
  ~VarlinkServer();
  VarlinkServer(const VarlinkServer&) = delete;
  VarlinkServer& operator=(const VarlinkServer&) = delete;

  // Register before or after start(); names are fully qualified.
  void add_interface(std::string name, std::string idl_text);
  void add_method(std::string fq_method, Handler handler, Role required = Role::kNone);
  // The parameters of io.calibd.PermissionDenied for `call` refused `what` (e.g.
  // "StartSession with write: true"), which needs `needed`: the peer's uid and role and a
  // sentence saying who may (the configured groups by name) that clients print as it is.
  nlohmann::json permission_denied(const VarlinkCall& call, const std::string& what, Role needed) const;
  // Called on the loop thread with the client_id of every connection that closes (peer hung
  // up, dropped, protocol error) — not for the connections stop() closes at shutdown.
  void on_client_closed(std::function<void(std::uint64_t client_id)> callback);

  // Creates the directory, binds, listens and registers with the loop. A stale socket
  // file (nobody accepting) is replaced; a live one is kBusy. With inherited_listen_fd the
  // passed socket is served as it is.
  Result<void> start();
  // Closes every connection and the listening socket and unlinks the socket file.
  void stop();

  std::size_t client_count() const noexcept { return connections_.size(); }
  const ServerStats& stats() const noexcept { return stats_; }
  const ServerOptions& options() const noexcept { return options_; }

 private:
  friend class Connection;
  struct Method {
    Handler handler;
    Role required = Role::kNone;
  };

  Result<void> adopt_listen_socket(int fd);
  void on_accept();
  void pause_accepting();  // EMFILE: stop polling the listen fd for a moment
  void dispatch(VarlinkCall call, std::shared_ptr<VarlinkReply> reply);
  void service_call(const VarlinkCall& call, const std::shared_ptr<VarlinkReply>& reply);
  void connection_closed(std::uint64_t client_id);
  AccessRules access_rules() const;  // groups looked up now: one created later counts

  runtime::EventLoop& loop_;
  ServerOptions options_;
  int listen_fd_ = -1;
  runtime::TimerId accept_pause_timer_ = 0;
  bool created_socket_ = false;
  std::map<std::string, std::string> interfaces_;  // name → IDL text
  std::map<std::string, Method> methods_;
  std::map<std::uint64_t, std::shared_ptr<Connection>> connections_;
  std::uint64_t next_client_id_ = 1;
  std::function<void(std::uint64_t)> on_client_closed_;
  bool stopping_ = false;
  ServerStats stats_;
};

}  // namespace calib::control
