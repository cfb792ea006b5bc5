// SPDX-License-Identifier: MIT
// io.calibd.WriteCalibration over the flash commit flow (see flash_methods.hpp).
#include "flash_methods.hpp"

#include <spdlog/spdlog.h>

#include <vector>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/device_commit_target.hpp"
#include "calib/runtime/clock.hpp"
#include "calib/solver/result_json.hpp"
#include "device_busy.hpp"
#include "method_binding.hpp"

namespace calib::service {
namespace {
using nlohmann::json;
}  // namespace

void FlashMethods::register_methods(control::VarlinkServer& server) {
  bind_method(server, "io.calibd.WriteCalibration", this, &FlashMethods::write_calibration, control::Role::kAdmin);
}

bool FlashMethods::samples(const std::string& serial, std::span<const drivers::Sample> samples) {
  auto it = writes_.find(serial);
  if (it == writes_.end()) return false;
  auto flow = it->second;  // the flow may finish (and leave the map) while it is fed
  flow->feed(samples);
  return true;
}

void FlashMethods::detached(const std::string& serial) {
  if (auto it = writes_.find(serial); it != writes_.end()) {
    auto flow = it->second;
    flow->target_gone();
  }
}

void FlashMethods::restore_done(const std::string& serial, const flash::RestoreReport& report) {
  if (auto it = writes_.find(serial); it != writes_.end()) {
    auto flow = it->second;
    flow->restore_done(report);
  }
}

void FlashMethods::tick() {
  std::vector<std::shared_ptr<flash::CommitFlow>> flows;
  for (const auto& [serial, flow] : writes_) flows.push_back(flow);
  for (const auto& flow : flows) flow->tick();
}

void FlashMethods::write_calibration(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "device", id, reply)) return;
  std::optional<bool> verify;
  if (!get_opt(call.parameters, "verify", verify, reply)) return;
  if (!call.parameters.contains("calibration") || !call.parameters["calibration"].is_object()) {
    invalid(reply, "calibration", "an object in the calibctl solve JSON shape");
    return;
  }
  auto result = solver::result_from_json(call.parameters["calibration"]);
  if (!result) {
    invalid(reply, "calibration", result.error().message);
    return;
  }
  const auto* d = ctx_.device(id);
  if (d == nullptr) {
    reply_missing_device(ctx_.store, reply, id);
    return;
  }
  if (auto s = sessions_.active_of(d->serial)) {
    reply->error(idl_errors::kDeviceBusy, device_busy(d->id, *s));
    return;
  }
  if (busy(d->serial)) {  // a write, or the restore of a lost write, runs
    reply->error(idl_errors::kDeviceBusy, device_being_written(d->id));
    return;
  }
  const auto& caps = d->device->capabilities();
  if (!caps.flash_calibration) {
    reply->error(idl_errors::kUnsupported, {{"id", d->id}, {"reason", "the device has no flash calibration"}});
    return;
  }
  auto value = flash::calibration_from_result(*result, static_cast<std::uint64_t>(now_s()));
  if (!value) {
    invalid(reply, "calibration", value.error().message);
    return;
  }
  const auto& defaults = ctx_.defaults;
  flash::CommitRequest request;
  // What the device cannot hold stays host-side (docs/daemon.md §Host-side calibration).
  const drivers::StoragePlan plan = d->device->plan_storage(*value);
  if (!plan.complete) {
    request.host_part = flash::HostPartRequest{*value, plan.host_side, "", value->calibrated_unix_s, std::nullopt};
    request.value = plan.on_device;
  } else {
    request.value = std::move(*value);
  }
  request.result = *result;
  request.verify.enabled = verify.value_or(true);
  request.verify.rate_hz = caps.rate_hz > 0 ? caps.rate_hz : 100.0;
  request.verify.verify_s = defaults.verify_s;
  request.verify.block_s = defaults.block_s;
  request.verify.still_factor = defaults.thresholds.still_factor;
  request.verify.still_ceiling_mps2 = defaults.thresholds.still_threshold_mps2;
  request.verify.timeout_s = defaults.verify_timeout_s;
  request.return_wait_s = ctx_.limits.device_return_wait_s;
  const std::string serial = d->serial;
  const std::uint32_t uid = call.peer.uid;
  std::weak_ptr<bool> alive = alive_;
  flash::CommitCallbacks callbacks;
  callbacks.mono_s = runtime::mono_s;
  callbacks.audit = [this, alive, serial, uid](const flash::AuditEntry& a) {
    // A failure is logged and halts the daemon (Store::halt_reason): the device holds a record the store does not.
    if (!alive.expired()) (void)sessions_.on_flash_write("", serial, uid, a.old_generation, a.new_generation, a.text);
  };
  callbacks.lost = [this, alive, serial, uid](const flash::LostRecord& lost) {
    if (!alive.expired()) (void)restores_.lost("", serial, uid, lost);
  };
  callbacks.archive = [this, alive, serial](const drivers::CalibrationState& active) -> Result<void> {
    if (alive.expired()) return fail(ErrorCode::kState, "calibd is stopping");
    return sessions_.on_archive("", serial, active);
  };
  callbacks.done = [this, alive, serial, id, reply](const flash::CommitOutcome& o) {
    if (!alive.expired()) finish(serial, id, reply, o);
  };
  if (auto begun = sessions_.on_flash_begin("", serial, uid); !begun) {
    reply->error(idl_errors::kInternalError,
                 {{"message", "nothing written: the store cannot record the write: " + begun.error().message}});
    return;
  }
  auto flow = std::make_shared<flash::CommitFlow>(std::make_shared<flash::DeviceCommitTarget>(d->device),
                                                  ctx_.lanes.lane(serial), std::move(request), std::move(callbacks));
  writes_[serial] = flow;
  flow->start();
}

void FlashMethods::finish(const std::string& serial, const std::string& id, const ReplyPtr& reply,
                          const flash::CommitOutcome& o) {
  writes_.erase(serial);
  const json prev = o.previous_generation ? json(*o.previous_generation) : json(nullptr);
  const json kept = o.active_generation ? json(*o.active_generation) : json(nullptr);
  if (o.ok()) {
    if (!o.note.empty()) spdlog::warn("WriteCalibration {}: {}", serial, o.note);
    if (o.host_calibration) (void)sessions_.on_host_calibration(serial, *o.host_calibration);
    if (o.host_calibration_error) spdlog::warn("WriteCalibration {}: {}", serial, *o.host_calibration_error);
    reply->reply({{"generation", *o.written_generation}, {"previous_generation", prev}, {"verified", o.verified}});
    return;
  }
  const auto& f = *o.failure;
  spdlog::warn("WriteCalibration {}: {}", serial, o.error_text());
  if (f.step == flash::CommitStep::kVerify && f.check) {
    reply->error(idl_errors::kVerifyFailed, {{"device", id},
                                             {"norm_error_mps2", f.check->error_mps2},
                                             {"tolerance_mps2", f.check->tolerance_mps2},
                                             {"reason", o.reason_text()},
                                             {"generation_kept", kept}});
  } else if (f.step == flash::CommitStep::kVerify) {  // no verdict: timeout, unplug
    reply->error(idl_errors::kTimeout, {{"id", id}, {"step", o.error_text()}});
  } else {
    reply->error(idl_errors::kWriteFailed, {{"device", id},
                                            {"step", std::string(flash::step_name(f.step))},
                                            {"reason", o.reason_text()},
                                            {"generation_kept", kept}});
  }
}

}  // namespace calib::service
