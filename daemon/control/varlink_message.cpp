// SPDX-License-Identifier: MIT
// One varlink call message → CallMessage (see varlink_message.hpp).
#include "varlink_message.hpp"

namespace calib::control {

std::expected<CallMessage, std::string> decode_call_message(std::string_view text) {
  nlohmann::json msg = nlohmann::json::parse(text, nullptr, /*allow_exceptions=*/false);
  if (msg.is_discarded()) return std::unexpected(std::string("message is not valid JSON"));
  if (!msg.is_object()) return std::unexpected(std::string("message is not a JSON object"));
  auto method = msg.find("method");
  if (method == msg.end() || !method->is_string()) {
    return std::unexpected(std::string("call has no \"method\" string"));
  }
  CallMessage call;
  call.method = method->get<std::string>();
  call.parameters = nlohmann::json::object();
  if (auto p = msg.find("parameters"); p != msg.end() && !p->is_null()) {
    if (!p->is_object()) return std::unexpected(std::string("\"parameters\" is not an object"));
    call.parameters = std::move(*p);
  }
  auto flag = [&](const char* name) {
    auto f = msg.find(name);
    return f != msg.end() && f->is_boolean() && f->get<bool>();
  };
  call.more = flag("more");
  call.oneway = flag("oneway");
  return call;
}

}  // namespace calib::control
