// SPDX-License-Identifier: MIT
// io.calibd device methods (see device_methods.hpp).
#include "device_methods.hpp"

#include <set>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/device_commit_target.hpp"
#include "calib/flash/host_calibration.hpp"
#include "method_binding.hpp"

namespace calib::service {
namespace {

using nlohmann::json;

json caps_json(const drivers::Capabilities& c) {
  return {{"gyro", c.gyro},
          {"temperature", c.temperature},
          {"calibrated_output", c.calibrated_output},
          {"flash_calibration", c.flash_calibration},
          {"range_g", c.range_g},
          {"counts_per_g", c.counts_per_g},
          {"rates_hz", c.rates_hz},
          {"rate_hz", c.rate_hz},
          {"flash_slots", c.flash_slots}};
}

json stats_json(const drivers::StreamStats& s) {
  return {{"samples_received", s.samples_received},
          {"sequence_gaps", s.sequence_gaps},
          {"ring_overruns", s.ring_overruns},
          {"frames_rejected", s.frames_rejected},
          {"bytes_discarded", s.bytes_discarded},
          {"samples_out_of_range", s.samples_out_of_range},
          {"rate_excess_windows", s.rate_excess_windows}};
}

}  // namespace

void DeviceMethods::register_methods(control::VarlinkServer& server) {
  bind_method(server, "io.calibd.ListDevices", this, &DeviceMethods::list_devices);
  bind_method(server, "io.calibd.DescribeDevice", this, &DeviceMethods::describe_device);
  bind_method(server, "io.calibd.ReadCalibration", this, &DeviceMethods::read_calibration);
}

void DeviceMethods::attached(const pool::PoolDevice& d) {
  const auto& ident = d.device->identity();
  log_store_error(ctx_.store.upsert_device(
                      {d.serial, d.id, ident.family, ident.vendor, ident.model, ident.firmware, d.transport}, now_s()),
                  "device");
}

json DeviceMethods::device_json(const pool::PoolDevice& d) const {
  const auto& ident = d.device->identity();
  // What of any fit goes on the device and what stays with calibd (docs/daemon.md §Host-side calibration).
  const drivers::StoragePlan plan = d.device->plan_storage(flash::probe_model());
  const bool writes = d.device->capabilities().flash_calibration;
  std::string state = "streaming";
  json session_id = nullptr;
  if (auto s = sessions_.active_of(d.serial)) {
    session_id = s->id();
    const auto st = s->state();
    state = st == session::SessionState::kPaused                                               ? "paused"
            : st == session::SessionState::kWriting || st == session::SessionState::kVerifying ? "writing"
                                                                                               : "in_session";
  }
  if (flash_.busy(d.serial)) state = "writing";
  if (d.device->gone()) state = "gone";
  std::vector<std::string> warnings = d.device->warnings();
  if (ctx_.pool != nullptr) {
    if (auto w = ctx_.pool->stream_warning(d.serial)) warnings.push_back(*w);
  }
  return {{"id", d.id},
          {"serial", d.serial},
          {"family", ident.family},
          {"vendor", ident.vendor},
          {"model", ident.model},
          {"firmware", ident.firmware},
          {"transport", d.transport},
          {"state", state},
          {"capabilities", caps_json(d.device->capabilities())},
          {"stats", stats_json(d.device->stats())},
          {"warnings", warnings},
          {"stores", writes ? flash::stored_terms(plan) : std::string("nothing")},
          {"host_side", writes ? plan.host_side : std::string("everything (calibd stores nothing on this device)")},
          {"session", session_id}};
}

void DeviceMethods::list_devices(const VarlinkCall&, ReplyPtr reply) {
  json list = json::array();
  std::set<std::string> seen;
  if (ctx_.pool != nullptr) {
    for (const auto& [serial, d] : ctx_.pool->devices()) {
      list.push_back(device_json(d));
      seen.insert(serial);
    }
  }
  // Known but not connected: gone, or paused when a session waits for it.
  if (auto rows = ctx_.store.devices()) {
    for (const auto& row : *rows) {
      if (seen.contains(row.serial)) continue;
      auto s = sessions_.active_of(row.serial);
      list.push_back({{"id", row.id},
                      {"serial", row.serial},
                      {"family", row.family},
                      {"vendor", row.vendor},
                      {"model", row.model},
                      {"firmware", row.firmware},
                      {"transport", row.transport},
                      {"state", s ? "paused" : "gone"},
                      {"capabilities", caps_json(drivers::Capabilities{})},
                      {"stats", stats_json(drivers::StreamStats{})},
                      {"session", s ? json(s->id()) : json(nullptr)}});
    }
  }
  // Configured specs that can never open (device_pool.hpp): the operator sees why.
  json refused = json::array();
  // Specs tried and not open (yet): a silent or unparsable port, with why.
  json unrecognised = json::array();
  if (ctx_.pool != nullptr) {
    for (const auto& r : ctx_.pool->refused()) refused.push_back({{"spec", r.spec}, {"reason", r.reason}});
    for (const auto& r : ctx_.pool->unrecognised()) unrecognised.push_back({{"spec", r.spec}, {"reason", r.reason}});
  }
  reply->reply({{"devices", list}, {"refused", refused}, {"unrecognised", unrecognised}});
}

void DeviceMethods::queue(const VarlinkCall& call, const ReplyPtr& reply, const pool::PoolDevice& d,
                          const std::string& id, runtime::WorkerJob job) {
  const std::uint32_t uid = call.peer.uid;
  const int limit = ctx_.limits.max_queued_requests_per_uid;
  int& waiting = queued_[uid];
  if (waiting >= limit) {
    reply->error(idl_errors::kTooManyRequests, {{"uid", uid}, {"limit", limit}});
    return;
  }
  ++waiting;
  std::weak_ptr<bool> alive = alive_;
  auto release = [this, alive, uid] {
    if (alive.expired()) return;
    if (auto it = queued_.find(uid); it != queued_.end() && --it->second <= 0) queued_.erase(it);
  };
  ctx_.lanes.submit_by(
      d.serial, ctx_.limits.device_request_deadline,
      [job = std::move(job), release]() -> runtime::Continuation {
        auto next = job();
        return [next = std::move(next), release] {
          release();
          if (next) next();
        };
      },
      [reply, id, release] {
        release();
        reply->error(idl_errors::kTimeout, {{"id", id}, {"step", "queued"}});
      });
}

void DeviceMethods::describe_device(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "id", id, reply)) return;
  const auto* d = ctx_.device(id);
  if (d == nullptr) {
    reply_missing_device(ctx_.store, reply, id);
    return;
  }
  json dev = device_json(*d);
  // What the device cannot hold of its latest calibration (the store's row, null if none).
  json host = nullptr;
  auto row = ctx_.store.host_calibration(d->serial);
  if (!row) {
    log_store_error(std::unexpected(row.error()), "host calibration");
  } else if (*row) {
    host = **row;
  }
  auto target = std::make_shared<flash::DeviceCommitTarget>(d->device);
  queue(call, reply, *d, id, [target, dev, host, reply]() -> runtime::Continuation {
    auto info = target->read();
    json cal = info ? flash::calibration_json(*info) : json(nullptr);
    return [reply, dev, cal, host]() {
      reply->reply({{"device", dev}, {"calibration", cal}, {"host_calibration", host}});
    };
  });
}

void DeviceMethods::read_calibration(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "device", id, reply)) return;
  const auto* d = ctx_.device(id);
  if (d == nullptr) {
    reply_missing_device(ctx_.store, reply, id);
    return;
  }
  auto target = std::make_shared<flash::DeviceCommitTarget>(d->device);
  queue(call, reply, *d, id, [target, reply, id]() -> runtime::Continuation {
    auto info = target->read();
    if (!info) {
      const Error e = info.error();
      return [reply, e, id]() {
        if (e.code == ErrorCode::kTimeout) {
          reply->error(idl_errors::kTimeout, {{"id", id}, {"step", "read"}});
        } else if (e.code == ErrorCode::kDeviceGone) {
          reply->error(idl_errors::kDeviceGone, {{"id", id}});
        } else {
          reply->error(idl_errors::kUnsupported, {{"id", id}, {"reason", error_text(e)}});
        }
      };
    }
    json cal = flash::calibration_json(*info);
    return [reply, cal]() { reply->reply({{"calibration", cal}}); };
  });
}

}  // namespace calib::service
