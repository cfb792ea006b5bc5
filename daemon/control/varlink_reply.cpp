// SPDX-License-Identifier: MIT
// VarlinkReply: the handle a method handler answers through, now or later. It outlives
// its connection safely (weak reference) and forwards calls made off the loop thread.
#include <utility>

#include "varlink_connection.hpp"
#include "varlink_server.hpp"

namespace calib::control {

VarlinkReply::VarlinkReply(runtime::EventLoop& loop, std::weak_ptr<Connection> connection, bool more, bool oneway,
                           std::uint64_t client_id)
    : loop_(loop), connection_(std::move(connection)), more_(more), oneway_(oneway), client_id_(client_id) {}

bool VarlinkReply::open() const {
  if (finished_ || oneway_) return false;
  auto conn = connection_.lock();
  return conn && !conn->closed();
}

void VarlinkReply::reply(nlohmann::json params, bool continues) {
  if (!params.is_object()) params = nlohmann::json::object();
  const bool final_reply = !(continues && more_);
  nlohmann::json message{{"parameters", std::move(params)}};
  if (!final_reply) message["continues"] = true;
  send(std::move(message), final_reply);
}

void VarlinkReply::error(std::string fq_error, nlohmann::json params) {
  if (!params.is_object()) params = nlohmann::json::object();
  send({{"error", std::move(fq_error)}, {"parameters", std::move(params)}}, true);
}

void VarlinkReply::invalid_parameter(std::string parameter_name) {
  error(kErrInvalidParameter, {{"parameter", std::move(parameter_name)}});
}

void VarlinkReply::send(nlohmann::json message, bool final_reply) {
  if (loop_.running() && !loop_.in_loop_thread()) {
    // Keep the reply alive until the loop runs the forwarded send.
    loop_.post([self = shared_from_this(), message = std::move(message), final_reply]() mutable {
      self->send(std::move(message), final_reply);
    });
    return;
  }
  if (finished_) return;
  if (oneway_) {
    finished_ = true;
    return;
  }
  auto conn = connection_.lock();
  if (!conn || conn->closed()) {
    finished_ = true;
    return;
  }
  conn->send(message);
  if (final_reply) {
    finished_ = true;
    on_close_ = nullptr;
    conn->finish_call();
  }
}

void VarlinkReply::on_close(std::function<void()> callback) {
  if (!finished_ && !oneway_) {
    auto conn = connection_.lock();
    if (conn && !conn->closed()) {
      on_close_ = std::move(callback);
      return;
    }
  }
  if (callback && !finished_) callback();
}

void VarlinkReply::connection_closed() {
  finished_ = true;
  if (auto cb = std::move(on_close_)) cb();
}

}  // namespace calib::control
