// SPDX-License-Identifier: MIT
// One varlink client connection: framing, in-order dispatch of pipelined calls, bounded
// non-blocking output. See varlink_connection.hpp for the failures it survives.
#include "varlink_connection.hpp"

#include <sys/epoll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cerrno>

#include "varlink_message.hpp"

namespace calib::control {
namespace {

constexpr std::size_t kReadChunkBytes = 64 * 1024;

}  // namespace

Connection::Connection(VarlinkServer& server, runtime::EventLoop& loop, int fd, std::uint64_t id, PeerCredentials peer,
                       Role role, std::string user)
    : server_(server), loop_(loop), fd_(fd), id_(id), peer_(peer), role_(role), user_(std::move(user)) {}

Connection::~Connection() {
  if (fd_ >= 0) ::close(fd_);
}

Result<void> Connection::attach() {
  interest_ = EPOLLIN | EPOLLRDHUP;
  std::weak_ptr<Connection> weak = weak_from_this();
  return loop_.add_fd(fd_, interest_, [weak](std::uint32_t events) {
    if (auto self = weak.lock()) self->on_events(events);
  });
}

void Connection::on_events(std::uint32_t events) {
  auto self = shared_from_this();  // close() below may drop the server's reference
  if (events & EPOLLERR) {
    close();
    return;
  }
  if ((events & EPOLLOUT) && !closed()) flush();
  if ((events & (EPOLLIN | EPOLLRDHUP | EPOLLHUP)) && !closed()) read_available();
  if (!closed() && (events & EPOLLHUP)) {
    // Both directions are gone: nothing we queue can be delivered.
    close();
    return;
  }
  if (!closed()) update_interest();
}

void Connection::read_available() {
  std::array<char, kReadChunkBytes> buf{};
  const std::size_t max_msg = server_.options().max_message_bytes;
  while (!closed() && !closing_ && !peer_eof_ && pending_.size() < server_.options().max_pipelined_calls) {
    const ssize_t n = ::recv(fd_, buf.data(), buf.size(), 0);
    if (n > 0) {
      in_.append(buf.data(), static_cast<std::size_t>(n));
      parse_messages();
      if (!closing_ && in_.size() > max_msg) {
        // An unterminated message already longer than allowed.
        fail_and_close(kErrMessageTooLarge, {{"max_bytes", max_msg}});
      }
      continue;
    }
    if (n == 0) {
      peer_eof_ = true;
      break;
    }
    if (errno == EINTR) continue;
    if (errno == EAGAIN || errno == EWOULDBLOCK) break;
    close();
    return;
  }
  pump();
  if (!closed() && peer_eof_ && !active_ && pending_.empty() && queued_bytes() == 0) close();
}

void Connection::parse_messages() {
  std::size_t start = 0;
  const std::size_t max_msg = server_.options().max_message_bytes;
  while (!closing_) {
    const std::size_t nul = in_.find('\0', start);
    if (nul == std::string::npos) break;
    const std::string_view text(in_.data() + start, nul - start);
    start = nul + 1;
    if (text.size() > max_msg) {
      fail_and_close(kErrMessageTooLarge, {{"max_bytes", max_msg}});
      break;
    }
    if (!parse_one(text)) break;
  }
  in_.erase(0, start);
}

bool Connection::parse_one(std::string_view text) {
  auto decoded = decode_call_message(text);
  if (!decoded) {
    fail_and_close(kErrProtocolError, {{"reason", decoded.error()}});
    return false;
  }
  VarlinkCall call;
  call.method = std::move(decoded->method);
  call.parameters = std::move(decoded->parameters);
  call.more = decoded->more;
  call.oneway = decoded->oneway;
  call.peer = peer_;
  call.client_id = id_;
  call.role = role_;
  call.peer_user = user_;
  pending_.push_back(std::move(call));
  return true;
}

void Connection::pump() {
  if (in_pump_) return;  // a handler answered synchronously; the outer loop continues
  in_pump_ = true;
  auto self = shared_from_this();
  while (!closed() && !active_ && !pending_.empty()) {
    VarlinkCall call = std::move(pending_.front());
    pending_.pop_front();
    auto reply = std::make_shared<VarlinkReply>(loop_, weak_from_this(), call.more, call.oneway, id_);
    if (!call.oneway) active_ = reply;
    server_.dispatch(std::move(call), reply);
  }
  in_pump_ = false;
  // parse_messages() consumes every complete message, so nothing is left to parse here;
  // reading may have paused at the pipelining limit and resumes through the interest.
  if (!closed()) update_interest();
}

void Connection::finish_call() {
  active_.reset();
  pump();
  if (!closed() && (closing_ || peer_eof_) && !active_ && pending_.empty() && queued_bytes() == 0) {
    close();
  }
}

void Connection::send(const nlohmann::json& message) {
  if (closed()) return;
  out_ += message.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
  out_.push_back('\0');
  flush();
  if (closed()) return;
  if (queued_bytes() > server_.options().max_queued_bytes_per_client) {
    ++server_.stats_.clients_dropped_slow;
    close();
    return;
  }
  update_interest();
}

void Connection::flush() {
  while (!closed() && queued_bytes() > 0) {
    const ssize_t n = ::send(fd_, out_.data() + out_offset_, queued_bytes(), MSG_NOSIGNAL);
    if (n > 0) {
      out_offset_ += static_cast<std::size_t>(n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) break;
    close();  // EPIPE, ECONNRESET: the peer is gone
    return;
  }
  if (queued_bytes() == 0) {
    out_.clear();
    out_offset_ = 0;
    if (closing_ || (peer_eof_ && !active_ && pending_.empty())) close();
  } else if (out_offset_ > kReadChunkBytes && out_offset_ * 2 > out_.size()) {
    out_.erase(0, out_offset_);
    out_offset_ = 0;
  }
}

void Connection::fail_and_close(const char* fq_error, nlohmann::json params) {
  ++server_.stats_.protocol_errors;
  pending_.clear();
  closing_ = true;
  send({{"error", fq_error}, {"parameters", std::move(params)}});
  if (!closed() && queued_bytes() == 0) close();
}

void Connection::update_interest() {
  if (closed()) return;
  // After the peer's EOF, RDHUP would be reported forever (level-triggered): drop it.
  std::uint32_t want = peer_eof_ ? 0u : static_cast<std::uint32_t>(EPOLLRDHUP);
  if (!closing_ && !peer_eof_ && pending_.size() < server_.options().max_pipelined_calls) {
    want |= EPOLLIN;
  }
  if (queued_bytes() > 0) want |= EPOLLOUT;
  if (want != interest_) {
    interest_ = want;
    if (!loop_.modify_fd(fd_, want)) close();
  }
}

void Connection::close() {
  if (closed()) return;
  auto self = shared_from_this();
  loop_.remove_fd(fd_);
  ::close(fd_);
  fd_ = -1;
  pending_.clear();
  out_.clear();
  out_offset_ = 0;
  if (auto active = std::move(active_)) active->connection_closed();
  server_.connection_closed(id_);
}

}  // namespace calib::control
