// SPDX-License-Identifier: MIT
// What every io.calibd method group shares — the event loop, the varlink server, the store,
// the solver's worker, the per-device request lanes, the device pool, the session defaults
// and the request limits — and the small helpers they all use to read parameters and to
// reply with the interface's errors (idl_errors.hpp).
#pragma once

#include <chrono>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calib/pool/device_pool.hpp"
#include "calib/runtime/event_loop.hpp"
#include "calib/runtime/executor.hpp"
#include "calib/runtime/lanes.hpp"
#include "calib/service/idl_errors.hpp"
#include "calib/session/session_types.hpp"
#include "calib/store/store.hpp"
#include "varlink_server.hpp"

namespace calib::service {

using ReplyPtr = std::shared_ptr<control::VarlinkReply>;
using control::VarlinkCall;

// Bounds on device requests and on a device lost during a flash write (docs/daemon.md §requests).
struct ServiceLimits {
  // A DescribeDevice / ReadCalibration that has not reached its device by then is answered
  // Timeout (step "queued") without touching the device.
  std::chrono::milliseconds device_request_deadline{5000};
  // DescribeDevice / ReadCalibration calls of one uid waiting for their devices at a time;
  // more are refused with TooManyRequests.
  int max_queued_requests_per_uid = 16;
  // How long a flash flow whose device vanished with an unverified record active waits for
  // the device to return before it ends with the restore pending.
  double device_return_wait_s = 60.0;
};

struct ServiceContext {
  runtime::EventLoop& loop;
  control::VarlinkServer& server;
  store::Store& store;
  runtime::Executor& executor;       // the solver's worker (never a device request)
  runtime::Lanes& lanes;             // one lane per device serial: every blocking device request
  session::SessionOptions defaults;  // thresholds, collect_s, verify_s, ... from the config file
  ServiceLimits limits;
  pool::DevicePool* pool = nullptr;

  const pool::PoolDevice* device(const std::string& id_or_serial) const {
    return pool != nullptr ? pool->find(id_or_serial) : nullptr;
  }
};

double now_s();                          // wall clock, seconds since the epoch
std::string error_text(const Error& e);  // "Timeout: no reply"
void log_store_error(const Result<void>& r, const char* what);
Result<void> logged(Result<void> r, const char* what);  // log_store_error, then r

void invalid(const ReplyPtr& reply, const std::string& parameter, const std::string& reason);
// DeviceGone for a device the store knows (by id or serial), else DeviceNotFound.
void reply_missing_device(store::Store& store, const ReplyPtr& reply, const std::string& id);

// Typed optional parameter access; false (and an InvalidParameter reply) when the type is wrong.
template <typename T>
bool get_opt(const nlohmann::json& params, const char* name, std::optional<T>& out, const ReplyPtr& reply) {
  auto it = params.find(name);
  if (it == params.end() || it->is_null()) return true;
  const char* expected = nullptr;
  if constexpr (std::is_same_v<T, double>) {
    if (!it->is_number()) expected = "expected a number";
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!it->is_boolean()) expected = "expected a bool";
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!it->is_string()) expected = "expected a string";
  } else if constexpr (std::is_integral_v<T>) {
    if (!it->is_number_integer()) expected = "expected an integer";
  }
  if (expected != nullptr) {
    invalid(reply, name, expected);
    return false;
  }
  out = it->get<T>();
  return true;
}

// A required string; a missing one is the varlink standard InvalidParameter.
bool get_string(const nlohmann::json& params, const char* name, std::string& out, const ReplyPtr& reply);

}  // namespace calib::service
