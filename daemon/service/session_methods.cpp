// SPDX-License-Identifier: MIT
// io.calibd session methods (see session_methods.hpp).
#include "session_methods.hpp"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <ctime>
#include <random>
#include <set>

#include "calib/session/options_codec.hpp"
#include "calib/solver/minimum_poses.hpp"
#include "device_busy.hpp"
#include "event_json.hpp"
#include "method_binding.hpp"
#include "session_export.hpp"
#include "session_start_checks.hpp"

namespace calib::service {
namespace {

using nlohmann::json;

std::string new_session_id() {
  static std::mt19937_64 rng(std::random_device{}());
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[48];
  std::strftime(buf, sizeof buf, "%Y%m%dT%H%M%SZ", &tm);
  char tail[16];
  std::snprintf(tail, sizeof tail, "-%04x", static_cast<unsigned>(rng() & 0xFFFF));
  return std::string(buf) + tail;
}

// Session control (ConfirmPose, SkipPose, RedoPose, Abort) belongs to the session's owner
// (the uid that started it) and to admins; anyone else gets PermissionDenied naming the owner.
bool may_control(const VarlinkCall& call, std::uint32_t owner_uid, const ReplyPtr& reply) {
  if (call.role == control::Role::kAdmin || call.peer.uid == owner_uid) return true;
  const std::string method = call.method.substr(call.method.rfind('.') + 1);
  reply->error(idl_errors::kPermissionDenied,
               {{"method", call.method},
                {"uid", call.peer.uid},
                {"owner_uid", owner_uid},
                {"required", "admin"},
                {"role", control::role_name(call.role)},
                {"reason", method + ": the session belongs to " + control::describe_uid(owner_uid) +
                               "; only its owner or an admin may control it (you are " +
                               control::describe_uid(call.peer.uid) + ")"}});
  return false;
}

// The abort reason a finished session of an earlier run recorded with its outcomes.
json stored_abort_reason(store::Store& store, const std::string& id) {
  auto results = store.results(id);
  if (!results) return nullptr;
  for (const auto& r : *results) {
    if (r.contains("abort_reason") && r["abort_reason"].is_string()) return r["abort_reason"];
  }
  return nullptr;
}

void reply_session_error(const ReplyPtr& reply, const session::Session& s, const Error& e) {
  if (e.code == ErrorCode::kInvalidArgument) {
    invalid(reply, "pose_index", e.message);
  } else {
    reply->error(idl_errors::kWrongState,
                 {{"session", s.id()}, {"state", session::state_name(s.state())}, {"reason", e.message}});
  }
}

}  // namespace

void SessionMethods::register_methods(control::VarlinkServer& server) {
  bind_method(server, "io.calibd.StartSession", this, &SessionMethods::start_session);
  bind_method(server, "io.calibd.CheckSession", this, &SessionMethods::check_session);
  bind_method(server, "io.calibd.Subscribe", this, &SessionMethods::subscribe);
  bind_method(server, "io.calibd.ConfirmPose", this, &SessionMethods::confirm_pose);
  bind_method(server, "io.calibd.SkipPose", this, &SessionMethods::skip_pose);
  bind_method(server, "io.calibd.RedoPose", this, &SessionMethods::redo_pose);
  bind_method(server, "io.calibd.Abort", this, &SessionMethods::abort_session);
  bind_method(server, "io.calibd.GetResult", this, &SessionMethods::get_result);
  bind_method(server, "io.calibd.ListSessions", this, &SessionMethods::list_sessions);
  bind_method(server, "io.calibd.Export", this, &SessionMethods::export_session);
  server.on_client_closed([this](std::uint64_t client_id) { sessions_.client_closed(client_id); });
}

std::optional<SessionMethods::StartRequest> SessionMethods::checked_start(const VarlinkCall& call,
                                                                          const ReplyPtr& reply) const {
  const json& p = call.parameters;
  if (!p.contains("devices") || !p["devices"].is_array() || p["devices"].empty()) {
    invalid(reply, "devices", "a non-empty array of device ids");
    return std::nullopt;
  }
  auto decoded = session::decode_options(p, ctx_.defaults, session::OptionsSource::kRequest);
  if (!decoded) {
    invalid(reply, decoded.error().parameter, decoded.error().reason);
    return std::nullopt;
  }
  StartRequest r;
  r.options = std::move(*decoded);
  session::SessionOptions& o = r.options;
  o.uid = call.peer.uid;
  if (o.write && call.role != control::Role::kAdmin) {
    const std::string what = call.method.substr(call.method.rfind('.') + 1) + " with write: true";
    json denied = ctx_.server.permission_denied(call, what, control::Role::kAdmin);
    denied["method"] = call.method + " (write: true)";
    reply->error(idl_errors::kPermissionDenied, denied);
    return std::nullopt;
  }
  if (auto refused = check_plan(o)) {
    reply->error(refused->error, refused->parameters);
    return std::nullopt;
  }
  std::set<std::string> unique;
  for (const auto& item : p["devices"]) {
    if (!item.is_string()) {
      invalid(reply, "devices", "device ids are strings");
      return std::nullopt;
    }
    const auto id = item.get<std::string>();
    const auto* d = ctx_.device(id);
    if (d == nullptr) {
      reply_missing_device(ctx_.store, reply, id);
      return std::nullopt;
    }
    if (!unique.insert(d->serial).second) {
      invalid(reply, "devices", "device " + id + " is listed twice");
      return std::nullopt;
    }
    if (auto busy = sessions_.active_of(d->serial)) {
      reply->error(idl_errors::kDeviceBusy, device_busy(d->id, *busy));
      return std::nullopt;
    }
    if (flash_.busy(d->serial)) {
      reply->error(idl_errors::kDeviceBusy, device_being_written(d->id));
      return std::nullopt;
    }
    // A second reader on the port would take part of the samples of every pose.
    if (auto elsewhere = ctx_.pool != nullptr ? ctx_.pool->stream_warning(d->serial) : std::nullopt) {
      reply->error(idl_errors::kDeviceBusy, {{"id", d->id}, {"reason", *elsewhere}});
      return std::nullopt;
    }
    if (auto refused = check_device(o, d->id, d->device->capabilities(), r.warnings)) {
      reply->error(refused->error, refused->parameters);
      return std::nullopt;
    }
    r.slots.push_back({d->id, d->serial});
    r.devices.push_back(d->device);
  }
  return r;
}

void SessionMethods::check_session(const VarlinkCall& call, ReplyPtr reply) {
  auto r = checked_start(call, reply);
  if (!r) return;
  const auto& o = r->options;
  reply->reply({{"pose_count", o.plan.size()},
                {"minimum_poses", solver::minimum_poses(o.solve.model, o.solve.method, o.solve.temperature_terms)},
                {"warnings", r->warnings}});
}

void SessionMethods::start_session(const VarlinkCall& call, ReplyPtr reply) {
  auto checked = checked_start(call, reply);
  if (!checked) return;
  session::SessionOptions o = std::move(checked->options);
  std::vector<session::SlotSpec> slots = std::move(checked->slots);
  std::vector<std::shared_ptr<drivers::Device>> devices = std::move(checked->devices);
  const std::string id = new_session_id();
  store::SessionRow row;
  row.id = id;
  row.state = "starting";
  row.options = session::encode_options(o);
  row.created_s = now_s();
  for (const auto& s : slots) {
    row.serials.push_back(s.serial);
    row.ids.push_back(s.id);
  }
  if (auto ok = ctx_.store.create_session(row); !ok) {
    reply->error(idl_errors::kInternalError, {{"message", "store: " + ok.error().message}});
    return;
  }
  json poses = json::array();
  for (const auto& pose : o.plan) {
    poses.push_back({{"gravity", {pose.up.x(), pose.up.y(), pose.up.z()}}, {"label", pose.label}});
  }
  const auto count = o.plan.size();
  const bool detach = o.detach;
  const double idle_timeout_s = o.idle_timeout_s;
  auto s = sessions_.create(id, std::move(o), std::move(slots));
  sessions_.set_owner_connection(id, call.client_id);
  for (std::size_t i = 0; i < devices.size(); ++i) s->attach(s->serials()[i], devices[i]);
  spdlog::info("session {} started by uid {} on {} device(s){}", id, call.peer.uid, devices.size(),
               detach ? " (detached)" : "");
  reply->reply({{"session", id},
                {"pose_count", count},
                {"poses", poses},
                {"owner_uid", call.peer.uid},
                {"detach", detach},
                {"idle_timeout_s", idle_timeout_s},
                {"warnings", checked->warnings}});
  s->start();
}

void SessionMethods::subscribe(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return;
  std::optional<std::int64_t> from;
  if (!get_opt(call.parameters, "from_seq", from, reply)) return;
  auto row = ctx_.store.session(id);
  if (!row || !*row) {
    reply->error(idl_errors::kSessionNotFound, {{"session", id}});
    return;
  }
  auto events = ctx_.store.events(id, static_cast<std::uint64_t>(std::max<std::int64_t>(0, from.value_or(0))));
  if (!events) {
    reply->error(idl_errors::kInternalError, {{"message", events.error().message}});
    return;
  }
  if (!call.more) {
    // Without "more" a client gets the latest event only.
    if (events->empty()) {
      reply->error(idl_errors::kWrongState, {{"session", id}, {"state", (*row)->state}, {"reason", "no events yet"}});
    } else {
      reply->reply({{"event", events->back()}});
    }
    return;
  }
  for (const auto& ev : *events) {
    const bool last = ev.value("type", "") == "finished";
    reply->reply({{"event", ev}}, !last);
    if (last) return;
  }
  auto s = sessions_.find(id);
  if (!s || session::is_terminal(s->state())) {
    // Finished in an earlier run without a stored "finished" event (e.g. marked failed).
    json ev = {{"session", id},
               {"seq", events->empty() ? from.value_or(0) : events->back().value("seq", 0)},
               {"state", (*row)->state},
               {"type", "finished"},
               {"time_s", now_s()}};
    reply->reply({{"event", ev}}, false);
    return;
  }
  sessions_.add_subscriber(id, reply);
}

std::shared_ptr<session::Session> SessionMethods::pose_call_session(const VarlinkCall& call, const ReplyPtr& reply,
                                                                    std::optional<int>& pose) const {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return nullptr;
  if (!get_opt(call.parameters, "pose_index", pose, reply)) return nullptr;
  auto s = sessions_.find(id);
  if (!s) {
    reply->error(idl_errors::kSessionNotFound, {{"session", id}});
    return nullptr;
  }
  if (!may_control(call, s->options().uid, reply)) return nullptr;
  return s;
}

void SessionMethods::confirm_pose(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<int> pose;
  auto s = pose_call_session(call, reply, pose);
  if (!s) return;
  if (auto ok = s->confirm(pose); !ok) {
    reply_session_error(reply, *s, ok.error());
    return;
  }
  sessions_.touch(s->id());
  reply->reply(json::object());
}

void SessionMethods::skip_pose(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<int> pose;
  auto s = pose_call_session(call, reply, pose);
  if (!s) return;
  if (!pose) pose = sessions_.prompted_pose(s->id());  // default: the pose on the operator's screen
  if (!pose) {
    reply->error(idl_errors::kWrongState,
                 {{"session", s->id()}, {"state", session::state_name(s->state())}, {"reason", "no pose is prompted"}});
    return;
  }
  const auto& status = s->pose_status();
  if (*pose < 0 || static_cast<std::size_t>(*pose) >= status.size() ||
      status[static_cast<std::size_t>(*pose)] != session::PoseStatus::kPending) {
    invalid(reply, "pose_index", "pose_index is not a pending pose");
    return;
  }
  sessions_.touch(s->id());
  reply->reply({{"pose_index", *pose}});  // answer first: the skip may complete the plan and start solving
  if (auto ok = s->skip(*pose); !ok) spdlog::warn("SkipPose {}: {}", s->id(), ok.error().message);
}

void SessionMethods::redo_pose(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<int> pose;
  auto s = pose_call_session(call, reply, pose);
  if (!s) return;
  if (!pose) pose = sessions_.last_done_pose(s->id());  // default: the pose collected last
  if (!pose) {
    reply->error(idl_errors::kWrongState, {{"session", s->id()},
                                           {"state", session::state_name(s->state())},
                                           {"reason", "no pose has been collected yet"}});
    return;
  }
  if (auto ok = s->redo(*pose); !ok) {
    reply_session_error(reply, *s, ok.error());
    return;
  }
  sessions_.touch(s->id());
  reply->reply({{"pose_index", *pose}});
}

void SessionMethods::abort_session(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return;
  auto s = sessions_.find(id);
  if (!s) {
    auto row = ctx_.store.session(id);
    if (row && *row &&
        !session::is_terminal(session::parse_state((*row)->state).value_or(session::SessionState::kDone))) {
      if (!may_control(call, (*row)->options.value("uid", 0U), reply)) return;
      log_store_error(ctx_.store.set_session_state(id, "aborted", std::nullopt), "abort");
      reply->reply(json::object());
      return;
    }
    reply->error(idl_errors::kSessionNotFound, {{"session", id}});
    return;
  }
  if (!may_control(call, s->options().uid, reply)) return;
  if (session::is_terminal(s->state())) {
    reply->error(idl_errors::kWrongState,
                 {{"session", id}, {"state", session::state_name(s->state())}, {"reason", "the session has ended"}});
    return;
  }
  spdlog::info("session {} aborted by uid {}", id, call.peer.uid);
  s->abort();
  reply->reply(json::object());
}

void SessionMethods::get_result(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return;
  if (auto s = sessions_.find(id)) {
    json devices = json::array();
    for (const auto& o : s->outcomes()) devices.push_back(outcome_json(o));
    auto wall = s->wall_s();
    reply->reply({{"session", id},
                  {"state", session::state_name(s->state())},
                  {"wall_s", wall ? json(*wall) : json(nullptr)},
                  {"devices", devices},
                  {"owner_uid", s->options().uid},
                  {"detach", s->options().detach},
                  {"abort_reason", s->abort_reason() ? json(*s->abort_reason()) : json(nullptr)}});
    return;
  }
  auto row = ctx_.store.session(id);
  if (!row || !*row) {
    reply->error(idl_errors::kSessionNotFound, {{"session", id}});
    return;
  }
  auto results = ctx_.store.results(id);
  json devices = json::array();
  for (std::size_t i = 0; i < (*row)->serials.size(); ++i) {
    const auto& serial = (*row)->serials[i];
    json entry = {{"id", (*row)->ids[i]}, {"serial", serial},      {"result", nullptr}, {"written", false},
                  {"verified", false},    {"generation", nullptr}, {"error", nullptr}};
    if (results) {
      for (const auto& r : *results) {
        if (r.value("serial", "") == serial) entry = r;
      }
    }
    devices.push_back(entry);
  }
  reply->reply({{"session", id},
                {"state", (*row)->state},
                {"wall_s", (*row)->wall_s ? json(*(*row)->wall_s) : json(nullptr)},
                {"devices", devices},
                {"owner_uid", (*row)->options.value("uid", 0U)},
                {"detach", (*row)->options.value("detach", false)},
                {"abort_reason", stored_abort_reason(ctx_.store, id)}});
}

void SessionMethods::list_sessions(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<std::string> state;
  std::optional<int> limit;
  if (!get_opt(call.parameters, "state", state, reply) || !get_opt(call.parameters, "limit", limit, reply)) return;
  auto rows = ctx_.store.sessions(state.value_or(""), std::clamp(limit.value_or(100), 1, 10000));
  if (!rows) {
    reply->error(idl_errors::kInternalError, {{"message", rows.error().message}});
    return;
  }
  json list = json::array();
  for (const auto& r : *rows) {
    int done = 0;
    if (auto ps = ctx_.store.pose_status(r.id)) {
      for (const auto& [pose, st] : *ps) done += st == "done" ? 1 : 0;
    }
    list.push_back({{"session", r.id},
                    {"state", r.state},
                    {"devices", r.ids},
                    {"plan", r.options.value("plan", "")},
                    {"model", r.options.value("model", "")},
                    {"method", r.options.value("method", "")},
                    {"poses_done", done},
                    {"pose_count", r.options.contains("poses") ? r.options["poses"].size() : 0},
                    {"created_s", r.created_s},
                    {"wall_s", r.wall_s ? json(*r.wall_s) : json(nullptr)},
                    {"owner_uid", r.options.value("uid", 0U)},
                    {"detach", r.options.value("detach", false)},
                    {"abort_reason", r.state == "aborted" ? stored_abort_reason(ctx_.store, r.id) : json(nullptr)}});
  }
  reply->reply({{"sessions", list}});
}

void SessionMethods::export_session(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  std::string format;
  if (!get_string(call.parameters, "session", id, reply) || !get_string(call.parameters, "format", format, reply)) {
    return;
  }
  if (!is_export_format(format) && format != kSamplesFormat) {
    invalid(reply, "format", "json, yaml, csv, kalibr or samples");
    return;
  }
  auto& st = ctx_.store;
  auto row = st.session(id);
  if (row && !*row) {
    reply->error(idl_errors::kSessionNotFound, {{"session", id}});
    return;
  }
  if (format == kSamplesFormat) {
    auto samples = st.pose_samples(id);
    if (!samples) {
      reply->error(idl_errors::kInternalError, {{"message", samples.error().message}});
      return;
    }
    reply->reply({{"format", format}, {"content", render_samples_csv(id, *samples)}});
    return;
  }
  ExportInput in;
  std::optional<Error> error;
  const auto take = [&error](auto r, auto& out) {
    if (!r) {
      if (!error) error = r.error();
    } else {
      out = std::move(*r);
    }
  };
  if (!row)
    error = row.error();
  else
    in.session = **row;
  take(st.pose_windows(id), in.windows);
  take(st.pose_status(id), in.pose_status);
  take(st.results(id), in.results);
  take(st.events(id, 0), in.events);
  for (const auto& serial : in.session.serials) {
    const pool::PoolDevice* d = ctx_.device(serial);
    if (d != nullptr && d->device && d->device->capabilities().counts_per_g > 0.0) {
      in.units_per_g[serial] = d->device->capabilities().counts_per_g;
    }
  }
  if (error) {
    reply->error(idl_errors::kInternalError, {{"message", error->message}});
    return;
  }
  auto content = render_export(export_document(in), format);
  if (!content) {
    reply->error(idl_errors::kInternalError, {{"message", content.error().message}});
    return;
  }
  reply->reply({{"format", format}, {"content", *content}});
}

}  // namespace calib::service
