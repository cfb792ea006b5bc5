// SPDX-License-Identifier: MIT
// Assembly and device routing of the io.calibd service (see calibd_service.hpp).
#include "calibd_service.hpp"

#include <spdlog/spdlog.h>

namespace calib::service {

CalibdService::CalibdService(runtime::EventLoop& loop, control::VarlinkServer& server, store::Store& store,
                             runtime::Executor& solver_worker, runtime::Lanes& device_lanes,
                             session::SessionOptions defaults, ServiceLimits limits)
    : ctx_{loop, server, store, solver_worker, device_lanes, std::move(defaults), limits, nullptr},
      restores_(ctx_,
                [this](const std::string& serial, const flash::RestoreReport& report) {
                  flash_.restore_done(serial, report);
                  sessions_.restore_done(serial, report);
                }),
      sessions_(ctx_, restores_),
      flash_(ctx_, sessions_, restores_),
      devices_(ctx_, sessions_, flash_),
      session_methods_(ctx_, sessions_, flash_),
      history_(ctx_) {}

void CalibdService::register_methods() {
  devices_.register_methods(ctx_.server);
  session_methods_.register_methods(ctx_.server);
  flash_.register_methods(ctx_.server);
  history_.register_methods(ctx_.server);
}

void CalibdService::on_attached(const pool::PoolDevice& device) {
  devices_.attached(device);
  restores_.attached(device);  // the first request on the device's lane
  if (device.device->capabilities().calibrated_output) {
    auto dev = device.device;
    const std::string serial = device.serial;
    ctx_.lanes.lane(serial).submit([dev, serial]() -> runtime::Continuation {
      auto raw = dev->set_output_mode(drivers::OutputMode::kRaw);
      return [serial, raw] {
        if (!raw) spdlog::warn("device {}: cannot switch to raw output: {}", serial, raw.error().message);
      };
    });
  }
  sessions_.attached(device);
}

void CalibdService::on_detached(const std::string& serial) {
  sessions_.detached(serial);
  flash_.detached(serial);
}

void CalibdService::on_samples(const std::string& serial, std::span<const drivers::Sample> samples) {
  if (flash_.samples(serial, samples)) return;
  sessions_.samples(serial, samples);
}

void CalibdService::tick() {
  sessions_.tick();
  flash_.tick();
}

}  // namespace calib::service
