// SPDX-License-Identifier: MIT
// DeviceBusy parameters (see device_busy.hpp).
#include "device_busy.hpp"

#include "peer_access.hpp"

namespace calib::service {

nlohmann::json device_busy(const std::string& device_id, const session::Session& holder) {
  const std::uint32_t owner = holder.options().uid;
  return {{"id", device_id},
          {"session", holder.id()},
          {"owner_uid", owner},
          {"reason", "device " + device_id + " is held by session " + holder.id() + " of " +
                         control::describe_uid(owner) + " (" + std::string(session::state_name(holder.state())) +
                         "); it is free when that session ends: its owner finishes or aborts it, it is idle for " +
                         "its idle_timeout_s, or an admin aborts it (calibctl abort " + holder.id() + ")"}};
}

nlohmann::json device_being_written(const std::string& device_id) {
  return {
      {"id", device_id},
      {"session", nullptr},
      {"reason", "device " + device_id + " is being written or its last write restored; try again when that is done"}};
}

}  // namespace calib::service
