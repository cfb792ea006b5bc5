// SPDX-License-Identifier: MIT
// The io.calibd service (proto/control/io.calibd.varlink) assembled from its parts: the
// session registry (routing, restore, persistence, fan-out) and one group of methods per
// job — devices, sessions, flash, history. It routes the device pool's callbacks: samples of a device
// with a running direct write go to that write, all others to the session using the device.
// Everything runs on the event-loop thread; blocking device requests go to the device's
// lane (runtime::Lanes), the solver to its worker.
#pragma once

#include <span>
#include <string>

#include "device_methods.hpp"
#include "flash_methods.hpp"
#include "history_methods.hpp"
#include "pending_restores.hpp"
#include "service_context.hpp"
#include "session_methods.hpp"
#include "session_registry.hpp"

namespace calib::service {

class CalibdService {
 public:
  CalibdService(runtime::EventLoop& loop, control::VarlinkServer& server, store::Store& store,
                runtime::Executor& solver_worker, runtime::Lanes& device_lanes, session::SessionOptions defaults,
                ServiceLimits limits);

  void register_methods();
  Result<int> restore_sessions() { return sessions_.restore(); }
  void set_pool(pool::DevicePool* pool) { ctx_.pool = pool; }
  // SIGHUP: sessions started from now on use these defaults; running sessions keep theirs.
  void set_defaults(session::SessionOptions defaults) { ctx_.defaults = std::move(defaults); }

  // DevicePool callbacks. An attached device first gets the restore of a record it was lost
  // with (PendingRestores), then is put on raw output (a daemon that stopped or died during
  // a verification pose may have left it on calibrated output, and sessions only collect
  // raw samples).
  void on_attached(const pool::PoolDevice& device);
  void on_detached(const std::string& serial);
  void on_samples(const std::string& serial, std::span<const drivers::Sample> samples);
  // Periodic: session timeouts and verification deadlines.
  void tick();

 private:
  ServiceContext ctx_;
  PendingRestores restores_;
  SessionRegistry sessions_;
  FlashMethods flash_;
  DeviceMethods devices_;
  SessionMethods session_methods_;
  HistoryMethods history_;
};

}  // namespace calib::service
