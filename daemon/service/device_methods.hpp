// SPDX-License-Identifier: MIT
// io.calibd device methods: ListDevices, DescribeDevice, ReadCalibration. A device's state
// comes from the session using it and from a running direct flash write.
#pragma once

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

  ServiceContext& ctx_;
  const SessionRegistry& sessions_;
  const FlashMethods& flash_;
};

}  // namespace calib::service
