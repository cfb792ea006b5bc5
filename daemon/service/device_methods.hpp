// SPDX-License-Identifier: MIT
// io.calibd device methods: ListDevices, DescribeDevice, ReadCalibration. A device's state
// comes from the session using it and from a running direct flash write. The calibration
// read of DescribeDevice and ReadCalibration runs on the device's own lane within
// ServiceLimits::device_request_deadline (Timeout, step "queued", past it), and one uid may
// have at most max_queued_requests_per_uid of them waiting (TooManyRequests past it), so a
// silent device delays only the requests to itself and one client cannot fill the queues.
#pragma once

#include <cstdint>
#include <map>
#include <memory>

#include "flash_methods.hpp"
#include "service_context.hpp"
#include "session_registry.hpp"

namespace calib::service {

class DeviceMethods {
 public:
  DeviceMethods(ServiceContext& ctx, const SessionRegistry& sessions, const FlashMethods& flash)
      : ctx_(ctx), sessions_(sessions), flash_(flash) {}

  void register_methods(control::VarlinkServer& server);
  // Records the device in the store (known devices are "gone" rather than unknown later).
  void attached(const pool::PoolDevice& device);

 private:
  void list_devices(const VarlinkCall& call, ReplyPtr reply);
  void describe_device(const VarlinkCall& call, ReplyPtr reply);
  void read_calibration(const VarlinkCall& call, ReplyPtr reply);
  nlohmann::json device_json(const pool::PoolDevice& d) const;
  // Queues `job` on the device's lane for the caller (TooManyRequests instead when the
  // caller's uid is at its limit); past the deadline the caller gets Timeout instead.
  void queue(const VarlinkCall& call, const ReplyPtr& reply, const pool::PoolDevice& d, const std::string& id,
             runtime::WorkerJob job);

  ServiceContext& ctx_;
  const SessionRegistry& sessions_;
  const FlashMethods& flash_;
  std::map<std::uint32_t, int> queued_;  // uid → its calls waiting on device lanes
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace calib::service
