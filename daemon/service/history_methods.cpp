// SPDX-License-Identifier: MIT
// io.calibd.DeviceHistory (see history_methods.hpp).
#include "history_methods.hpp"

#include <algorithm>

#include "method_binding.hpp"

namespace calib::service {
namespace {

using nlohmann::json;

// Sessions read to find a device's: ListSessions' own upper bound.
constexpr int kMaxSessionsScanned = 10000;

json optional_generation(const std::optional<std::uint32_t>& g) {
  return g ? json(*g) : json(nullptr);
}

json flash_write_json(const store::FlashWriteRow& w) {
  return {{"session", w.session.empty() ? json(nullptr) : json(w.session)},
          {"uid", w.uid},
          {"time_s", w.time_s},
          {"old_generation", optional_generation(w.old_generation)},
          {"new_generation", optional_generation(w.new_generation)},
          {"error", w.error.empty() ? json(nullptr) : json(w.error)}};
}

}  // namespace

Result<std::optional<json>> device_history(store::Store& store, const pool::PoolDevice* live,
                                           const std::string& id_or_serial, int limit) {
  std::string serial;
  std::string id;
  if (live != nullptr) {
    serial = live->serial;
    id = live->id;
  }
  auto devices = store.devices();
  if (!devices) return std::unexpected(devices.error());
  for (const auto& d : *devices) {
    if (serial.empty() && (d.id == id_or_serial || d.serial == id_or_serial)) {
      serial = d.serial;
      id = d.id;
    }
  }
  auto rows = store.sessions("", kMaxSessionsScanned);
  if (!rows) return std::unexpected(rows.error());
  json sessions = json::array();
  for (const auto& r : *rows) {  // newest first
    std::size_t slot = r.serials.size();
    for (std::size_t i = 0; i < r.serials.size(); ++i) {
      const bool named = r.serials[i] == id_or_serial || (i < r.ids.size() && r.ids[i] == id_or_serial);
      if (r.serials[i] == serial || (serial.empty() && named)) slot = i;
    }
    if (slot == r.serials.size()) continue;
    if (serial.empty()) {
      serial = r.serials[slot];
      id = slot < r.ids.size() ? r.ids[slot] : serial;
    }
    if (static_cast<int>(sessions.size()) >= limit) continue;
    json outcome = nullptr;
    auto results = store.results(r.id);
    if (!results) return std::unexpected(results.error());
    for (const auto& o : *results) {
      if (o.value("serial", "") == serial) outcome = o;
    }
    sessions.push_back({{"session", r.id},
                        {"state", r.state},
                        {"created_s", r.created_s},
                        {"wall_s", r.wall_s ? json(*r.wall_s) : json(nullptr)},
                        {"plan", r.options.value("plan", "")},
                        {"model", r.options.value("model", "")},
                        {"method", r.options.value("method", "")},
                        {"g_mps2", r.options.value("g_mps2", json())},
                        {"owner_uid", r.options.value("uid", 0U)},
                        {"outcome", outcome}});
  }
  if (serial.empty()) return std::optional<json>{};
  std::reverse(sessions.begin(), sessions.end());
  auto writes = store.flash_writes(serial);
  if (!writes) return std::unexpected(writes.error());
  json flash = json::array();
  for (const auto& w : *writes) flash.push_back(flash_write_json(w));
  return std::optional<json>(
      json{{"device", id.empty() ? serial : id}, {"serial", serial}, {"sessions", sessions}, {"flash_writes", flash}});
}

void HistoryMethods::register_methods(control::VarlinkServer& server) {
  bind_method(server, "io.calibd.DeviceHistory", this, &HistoryMethods::device_history_call);
}

void HistoryMethods::device_history_call(const VarlinkCall& call, ReplyPtr reply) {
  std::string device;
  std::optional<int> limit;
  if (!get_string(call.parameters, "device", device, reply) || !get_opt(call.parameters, "limit", limit, reply)) {
    return;
  }
  if (limit && *limit < 1) {
    invalid(reply, "limit", "must be at least 1");
    return;
  }
  auto history = device_history(ctx_.store, ctx_.device(device), device, std::min(limit.value_or(1000), 10000));
  if (!history) {
    reply->error(idl_errors::kInternalError, {{"message", history.error().message}});
    return;
  }
  if (!*history) {
    reply->error(idl_errors::kDeviceNotFound, {{"id", device}});
    return;
  }
  reply->reply(**history);
}

}  // namespace calib::service
