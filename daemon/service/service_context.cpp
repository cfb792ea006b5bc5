// SPDX-License-Identifier: MIT
// Parameter and reply helpers of the io.calibd method groups (see service_context.hpp).
#include "service_context.hpp"

#include <spdlog/spdlog.h>

#include "calib/runtime/clock.hpp"

namespace calib::service {

double now_s() {
  return runtime::wall_s();
}

std::string error_text(const Error& e) {
  return std::string(error_code_name(e.code)) + ": " + e.message;
}

void log_store_error(const Result<void>& r, const char* what) {
  if (!r) spdlog::error("store: {}: {}", what, r.error().message);
}

Result<void> logged(Result<void> r, const char* what) {
  log_store_error(r, what);
  return r;
}

void invalid(const ReplyPtr& reply, const std::string& parameter, const std::string& reason) {
  reply->error(idl_errors::kInvalidParameter, {{"parameter", parameter}, {"reason", reason}});
}

void reply_missing_device(store::Store& store, const ReplyPtr& reply, const std::string& id) {
  if (auto rows = store.devices()) {
    for (const auto& row : *rows) {
      if (row.id == id || row.serial == id) {
        reply->error(idl_errors::kDeviceGone, {{"id", row.id}});
        return;
      }
    }
  }
  reply->error(idl_errors::kDeviceNotFound, {{"id", id}});
}

bool get_string(const nlohmann::json& params, const char* name, std::string& out, const ReplyPtr& reply) {
  std::optional<std::string> v;
  if (!get_opt(params, name, v, reply)) return false;
  if (!v) {
    reply->error(control::kErrInvalidParameter, {{"parameter", name}});
    return false;
  }
  out = *v;
  return true;
}

}  // namespace calib::service
