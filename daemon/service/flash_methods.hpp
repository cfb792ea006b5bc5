// SPDX-License-Identifier: MIT
// io.calibd.WriteCalibration: a direct flash write of a given calibration, run by the one
// commit flow (flash::CommitFlow) with its verification pose in place. While it runs the
// device is busy ("writing") and its samples go to the flow, not to a session. The flow's
// device requests run on the device's lane. A device lost with the unverified record active
// is handed to PendingRestores; the write's reply waits (ServiceLimits::device_return_wait_s)
// for the device's return and the restore. A device whose restore runs is busy too.
#pragma once

#include <map>
#include <memory>
#include <span>
#include <string>

#include "calib/flash/commit_flow.hpp"
#include "pending_restores.hpp"
#include "service_context.hpp"
#include "session_registry.hpp"

namespace calib::service {

class FlashMethods {
 public:
  FlashMethods(ServiceContext& ctx, SessionRegistry& sessions, PendingRestores& restores)
      : ctx_(ctx), sessions_(sessions), restores_(restores) {}

  void register_methods(control::VarlinkServer& server);

  bool busy(const std::string& serial) const { return writes_.contains(serial) || restores_.busy(serial); }
  // Routing from the device pool; samples() is false when no write of this device runs.
  bool samples(const std::string& serial, std::span<const drivers::Sample> samples);
  void detached(const std::string& serial);
  void restore_done(const std::string& serial, const flash::RestoreReport& report);
  void tick();

 private:
  void write_calibration(const VarlinkCall& call, ReplyPtr reply);
  void finish(const std::string& serial, const std::string& id, const ReplyPtr& reply,
              const flash::CommitOutcome& outcome);

  ServiceContext& ctx_;
  SessionRegistry& sessions_;
  PendingRestores& restores_;
  std::map<std::string, std::shared_ptr<flash::CommitFlow>> writes_;  // serial → running write
  std::shared_ptr<bool> alive_ = std::make_shared<bool>(true);
};

}  // namespace calib::service
