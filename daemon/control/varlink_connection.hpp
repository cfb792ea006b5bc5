// SPDX-License-Identifier: MIT
// One accepted client of the varlink server (internal to calib_control): NUL framing of
// the byte stream, a FIFO of pipelined calls answered one at a time, and a bounded,
// non-blocking output queue.
//
// Failures it survives: partial reads and writes (messages split anywhere, several in one
// read), a peer that stops reading (output over the limit → dropped), a peer that hangs
// up mid-reply (EPIPE, EPOLLHUP), oversize or malformed messages (typed error, then
// close), handlers that answer re-entrantly from inside dispatch or much later.
#pragma once

#include <cstdint>
#include <deque>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>

#include "varlink_server.hpp"

namespace calib::control {

class Connection : public std::enable_shared_from_this<Connection> {
 public:
  Connection(VarlinkServer& server, runtime::EventLoop& loop, int fd, std::uint64_t id, PeerCredentials peer, Role role,
             std::string user);
  ~Connection();
  Connection(const Connection&) = delete;
  Connection& operator=(const Connection&) = delete;

  Result<void> attach();  // registers with the loop
  std::uint64_t id() const noexcept { return id_; }
  bool closed() const noexcept { return fd_ < 0; }

  // Serialises `message`, appends the NUL and queues it; drops the client when its
  // queue exceeds the limit.
  void send(const nlohmann::json& message);
  // The active call sent its final reply: dispatch the next pipelined call.
  void finish_call();
  // Sends a protocol-level error, then closes once it is flushed.
  void fail_and_close(const char* fq_error, nlohmann::json params);
  void close();

 private:
  void on_events(std::uint32_t events);
  void read_available();
  void parse_messages();
  bool parse_one(std::string_view text);
  void pump();
  void flush();
  void update_interest();
  std::size_t queued_bytes() const noexcept { return out_.size() - out_offset_; }

  VarlinkServer& server_;
  runtime::EventLoop& loop_;
  int fd_;
  std::uint64_t id_;
  PeerCredentials peer_;
  Role role_;
  std::string user_;

  std::string in_;
  std::string out_;
  std::size_t out_offset_ = 0;
  std::deque<VarlinkCall> pending_;
  std::shared_ptr<VarlinkReply> active_;
  bool in_pump_ = false;
  bool peer_eof_ = false;
  bool closing_ = false;  // flush what is queued, read nothing more, then close
  std::uint32_t interest_ = 0;
};

}  // namespace calib::control
