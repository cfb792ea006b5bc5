// SPDX-License-Identifier: MIT
// Registers a member function of a method group as a varlink method handler. An exception
// escaping a handler is logged and answered with InternalError; it never reaches the loop.
// Every io.calibd method needs at least the operator role (docs/access.md); pass kAdmin for
// the ones that write to a device.
#pragma once

#include <spdlog/spdlog.h>

#include <exception>

#include "service_context.hpp"

namespace calib::service {

template <typename Group>
void bind_method(control::VarlinkServer& server, const char* method, Group* group,
                 void (Group::*fn)(const VarlinkCall&, ReplyPtr), control::Role required = control::Role::kOperator) {
  server.add_method(
      method,
      [group, fn](const VarlinkCall& call, ReplyPtr reply) {
        try {
          (group->*fn)(call, reply);
        } catch (const std::exception& e) {
          spdlog::error("{}: {}", call.method, e.what());
          if (reply && reply->open()) reply->error(idl_errors::kInternalError, {{"message", e.what()}});
        }
      },
      required);
}

}  // namespace calib::service
