// SPDX-License-Identifier: MIT
// Decoding of one varlink call message (the text between two NULs) into its method,
// parameters and flags, without any I/O, so the connection and the fuzz harness share it.
//
// Problem: the text comes from any local socket user. Failures it survives: invalid JSON
// (any bytes, deep nesting), a non-object, a missing or non-string "method", "parameters"
// that is not an object; each is a reason string for io.calibd.ProtocolError. "more" and
// "oneway" count only when they are the boolean true; unknown members are ignored.
#pragma once

#include <expected>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace calib::control {

struct CallMessage {
  std::string method;
  nlohmann::json parameters;  // always an object (empty when the call had none)
  bool more = false;
  bool oneway = false;
};

// The reason (for ProtocolError's "reason") when `text` is not a well-formed call.
std::expected<CallMessage, std::string> decode_call_message(std::string_view text);

}  // namespace calib::control
