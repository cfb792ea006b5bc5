// SPDX-License-Identifier: MIT
// io.calibd.DeviceHistory: every session and every flash write of one device, from the store,
// so it also answers for a device that is no longer connected. `calibctl history` prints it
// and `calibctl report` draws the drift of the parameters over the device's sessions from it.
// Reading is open to every peer that may connect (like ListSessions).
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "service_context.hpp"

namespace calib::service {

// The reply of DeviceHistory for the device known by `id_or_serial`, sessions oldest first
// (at most the newest `limit`), flash writes in the order they happened; nullopt when neither
// the store nor the pool knows the device. Store failures are errors.
Result<std::optional<nlohmann::json>> device_history(store::Store& store, const pool::PoolDevice* live,
                                                     const std::string& id_or_serial, int limit);

class HistoryMethods {
 public:
  explicit HistoryMethods(ServiceContext& ctx) : ctx_(ctx) {}
  void register_methods(control::VarlinkServer& server);

 private:
  void device_history_call(const VarlinkCall& call, ReplyPtr reply);
  ServiceContext& ctx_;
};

}  // namespace calib::service
