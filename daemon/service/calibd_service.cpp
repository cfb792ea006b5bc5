// io.calibd method handlers and session glue (see calibd_service.hpp).
#include "calibd_service.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <cmath>
#include <ctime>
#include <random>
#include <sstream>

#include "calib/flash/calibration_value.hpp"
#include "calib/flash/device_commit_target.hpp"
#include "calib/solver/result_json.hpp"
#include "calib/session/options_codec.hpp"
#include "calib/solver/solve.hpp"

namespace calib::control {
namespace {

using nlohmann::json;

constexpr const char* kErrDeviceNotFound = "io.calibd.DeviceNotFound";
constexpr const char* kErrSessionNotFound = "io.calibd.SessionNotFound";
constexpr const char* kErrInvalid = "io.calibd.InvalidParameter";
constexpr const char* kErrBusy = "io.calibd.DeviceBusy";
constexpr const char* kErrGone = "io.calibd.DeviceGone";
constexpr const char* kErrUnsupported = "io.calibd.Unsupported";
constexpr const char* kErrWrongState = "io.calibd.WrongState";
constexpr const char* kErrWriteFailed = "io.calibd.WriteFailed";
constexpr const char* kErrVerifyFailed = "io.calibd.VerifyFailed";
constexpr const char* kErrTimeout = "io.calibd.Timeout";
constexpr const char* kErrInternal = "io.calibd.InternalError";

double now_s() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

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

void invalid(const std::shared_ptr<VarlinkReply>& reply, const std::string& parameter, const std::string& reason) {
  reply->error(kErrInvalid, {{"parameter", parameter}, {"reason", reason}});
}

// Typed optional parameter access; false (and an error reply) when the type is wrong.
template <typename T>
bool get_opt(const json& params, const char* name, std::optional<T>& out, const std::shared_ptr<VarlinkReply>& reply) {
  auto it = params.find(name);
  if (it == params.end() || it->is_null()) return true;
  try {
    if constexpr (std::is_same_v<T, double>) {
      if (!it->is_number()) throw std::invalid_argument("expected a number");
    } else if constexpr (std::is_same_v<T, bool>) {
      if (!it->is_boolean()) throw std::invalid_argument("expected a bool");
    } else if constexpr (std::is_same_v<T, std::string>) {
      if (!it->is_string()) throw std::invalid_argument("expected a string");
    } else if constexpr (std::is_integral_v<T>) {
      if (!it->is_number_integer()) throw std::invalid_argument("expected an integer");
    }
    out = it->get<T>();
    return true;
  } catch (const std::exception& e) {
    invalid(reply, name, e.what());
    return false;
  }
}

bool get_string(const json& params, const char* name, std::string& out, const std::shared_ptr<VarlinkReply>& reply) {
  std::optional<std::string> v;
  if (!get_opt(params, name, v, reply)) return false;
  if (!v) {
    reply->error(kErrInvalidParameter, {{"parameter", name}});
    return false;
  }
  out = *v;
  return true;
}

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
          {"bytes_discarded", s.bytes_discarded}};
}

std::string error_text(const Error& e) { return std::string(error_code_name(e.code)) + ": " + e.message; }

// Minimal YAML for JSON values (block style; strings always quoted).
void to_yaml(const json& j, std::ostringstream& out, int indent) {
  const std::string pad(static_cast<std::size_t>(indent), ' ');
  if (j.is_object()) {
    if (j.empty()) {
      out << " {}\n";
      return;
    }
    out << "\n";
    for (const auto& [k, v] : j.items()) {
      out << pad << json(k).dump() << ":";
      if (v.is_structured() && !v.empty()) {
        to_yaml(v, out, indent + 2);
      } else {
        out << " " << (v.is_structured() ? (v.is_array() ? "[]" : "{}") : v.dump()) << "\n";
      }
    }
  } else if (j.is_array()) {
    if (j.empty()) {
      out << " []\n";
      return;
    }
    out << "\n";
    for (const auto& v : j) {
      out << pad << "-";
      if (v.is_structured() && !v.empty()) {
        to_yaml(v, out, indent + 2);
      } else {
        out << " " << (v.is_structured() ? (v.is_array() ? "[]" : "{}") : v.dump()) << "\n";
      }
    }
  } else {
    out << " " << j.dump() << "\n";
  }
}

}  // namespace

CalibdService::CalibdService(runtime::EventLoop& loop, VarlinkServer& server, store::Store& store, runtime::Executor& executor,
                             ServiceOptions options)
    : loop_(loop), server_(server), store_(store), executor_(executor), options_(std::move(options)) {}

CalibdService::~CalibdService() { *alive_ = false; }

void CalibdService::reply_missing_device(const ReplyPtr& reply, const std::string& id) {
  // A device the store knows (by id or serial) is unplugged, not unknown.
  if (auto rows = store_.devices()) {
    for (const auto& row : *rows) {
      if (row.id == id || row.serial == id) {
        reply->error(kErrGone, {{"id", row.id}});
        return;
      }
    }
  }
  reply->error(kErrDeviceNotFound, {{"id", id}});
}

void CalibdService::log_store_error(const Result<void>& r, const char* what) {
  if (!r) spdlog::error("store: {}: {}", what, r.error().message);
}

void CalibdService::register_methods() {
  const auto bind = [this](void (CalibdService::*fn)(const VarlinkCall&, ReplyPtr)) {
    return [this, fn](const VarlinkCall& call, ReplyPtr reply) {
      try {
        (this->*fn)(call, reply);
      } catch (const std::exception& e) {
        spdlog::error("{}: {}", call.method, e.what());
        if (reply && reply->open()) reply->error(kErrInternal, {{"message", e.what()}});
      }
    };
  };
  server_.add_method("io.calibd.ListDevices", bind(&CalibdService::list_devices));
  server_.add_method("io.calibd.DescribeDevice", bind(&CalibdService::describe_device));
  server_.add_method("io.calibd.StartSession", bind(&CalibdService::start_session));
  server_.add_method("io.calibd.Subscribe", bind(&CalibdService::subscribe));
  server_.add_method("io.calibd.ConfirmPose", bind(&CalibdService::confirm_pose));
  server_.add_method("io.calibd.SkipPose", bind(&CalibdService::skip_pose));
  server_.add_method("io.calibd.RedoPose", bind(&CalibdService::redo_pose));
  server_.add_method("io.calibd.Abort", bind(&CalibdService::abort_session));
  server_.add_method("io.calibd.GetResult", bind(&CalibdService::get_result));
  server_.add_method("io.calibd.WriteCalibration", bind(&CalibdService::write_calibration), /*admin=*/true);
  server_.add_method("io.calibd.ReadCalibration", bind(&CalibdService::read_calibration));
  server_.add_method("io.calibd.Export", bind(&CalibdService::export_session));
  server_.add_method("io.calibd.ListSessions", bind(&CalibdService::list_sessions));
}

// ---------------------------------------------------------------- sessions: plumbing

std::shared_ptr<session::Session> CalibdService::make_session(const std::string& id, session::SessionOptions options,
                                                              std::vector<session::SlotSpec> slots) {
  session::SessionDeps deps;
  deps.executor = &executor_;
  deps.observer = this;
  deps.solver.solve = [](std::span<const solver::PoseWindow> poses, const solver::SolveOptions& opt) {
    return solver::solve(poses, opt);
  };
  deps.solver.to_json = [](const solver::CalibrationResult& r) { return solver::result_to_json(r); };
  deps.now_s = now_s;
  auto s = std::make_shared<session::Session>(id, std::move(options), std::move(slots), std::move(deps));
  sessions_[id] = s;
  return s;
}

std::shared_ptr<session::Session> CalibdService::find_session(const std::string& id) const {
  auto it = sessions_.find(id);
  return it == sessions_.end() ? nullptr : it->second;
}

std::shared_ptr<session::Session> CalibdService::active_session_of(const std::string& serial) const {
  for (const auto& [id, s] : sessions_) {
    if (!session::is_terminal(s->state()) && s->uses(serial)) return s;
  }
  return nullptr;
}

Result<int> CalibdService::restore_sessions() {
  auto rows = store_.unfinished_sessions();
  if (!rows) return std::unexpected(rows.error());
  int restored = 0;
  for (const auto& row : *rows) {
    auto options = session::decode_options(row.options, session::SessionOptions{}, session::OptionsSource::kStored);
    if (!options) {
      spdlog::error("session {}: cannot restore: {}: {}", row.id, options.error().parameter, options.error().reason);
      log_store_error(store_.set_session_state(row.id, "failed", std::nullopt), "mark unrestorable session");
      continue;
    }
    session::RestoredState st;
    st.status.assign(options->plan.size(), session::PoseStatus::kPending);
    if (auto ps = store_.pose_status(row.id)) {
      for (const auto& [pose, status] : *ps) {
        if (pose < 0 || static_cast<std::size_t>(pose) >= st.status.size()) continue;
        st.status[static_cast<std::size_t>(pose)] = status == "done"      ? session::PoseStatus::kDone
                                                    : status == "skipped" ? session::PoseStatus::kSkipped
                                                                          : session::PoseStatus::kPending;
      }
    }
    if (auto w = store_.pose_windows(row.id)) st.windows = std::move(*w);
    if (auto seq = store_.last_event_seq(row.id)) st.last_seq = *seq;
    st.created_s = row.created_s;
    std::vector<session::SlotSpec> slots;
    for (std::size_t i = 0; i < row.serials.size(); ++i) {
      slots.push_back({i < row.ids.size() ? row.ids[i] : row.serials[i], row.serials[i]});
    }
    auto s = make_session(row.id, std::move(*options), std::move(slots));
    if (pool_ != nullptr) {
      for (const auto& serial : s->serials()) {
        if (const auto* d = pool_->find(serial)) s->attach(serial, d->device);
      }
    }
    s->start(std::move(st));
    spdlog::info("session {} restored ({} poses done, state {})", row.id, s->poses_done(),
                 session::state_name(s->state()));
    ++restored;
  }
  return restored;
}

void CalibdService::on_attached(const pool::PoolDevice& d) {
  const auto& ident = d.device->identity();
  log_store_error(store_.upsert_device({d.serial, d.id, ident.family, ident.vendor, ident.model, ident.firmware,
                                        d.transport},
                                       now_s()),
                  "device");
  if (auto s = active_session_of(d.serial)) s->attach(d.serial, d.device);
}

void CalibdService::on_detached(const std::string& serial) {
  if (auto s = active_session_of(serial)) s->detach(serial);
  if (auto it = direct_writes_.find(serial); it != direct_writes_.end()) it->second->target_gone();
}

void CalibdService::on_samples(const std::string& serial, std::span<const proto::Sample> samples) {
  if (auto it = direct_writes_.find(serial); it != direct_writes_.end()) {
    it->second->feed(samples);
    return;
  }
  if (auto s = active_session_of(serial)) s->feed(serial, samples);
}

void CalibdService::tick() {
  for (auto& [id, s] : sessions_) {
    if (!session::is_terminal(s->state())) s->tick();
  }
  // A flow may finish (and leave the map) inside tick().
  std::vector<std::shared_ptr<flash::CommitFlow>> flows;
  for (const auto& [serial, flow] : direct_writes_) flows.push_back(flow);
  for (const auto& flow : flows) flow->tick();
}

// ---------------------------------------------------------------- SessionObserver

void CalibdService::on_event(const std::string& session_id, const json& event) {
  log_store_error(store_.add_event(session_id, event.at("seq").get<std::uint64_t>(), event), "event");
  auto it = subscribers_.find(session_id);
  if (it == subscribers_.end()) return;
  const bool last = event.value("type", "") == "finished";
  auto subs = it->second;  // a reply may close and unsubscribe while we iterate
  for (auto& sub : subs) {
    if (sub.reply->open()) sub.reply->reply({{"event", event}}, !last);
  }
  if (last) subscribers_.erase(session_id);
}

void CalibdService::on_pose_window(const std::string& session_id, const std::string& serial, int pose_index,
                                   const solver::PoseWindow& window) {
  log_store_error(store_.put_pose_window(session_id, serial, pose_index, window), "pose window");
}

void CalibdService::on_pose_status(const std::string& session_id, int pose_index, session::PoseStatus status) {
  const char* text = status == session::PoseStatus::kDone      ? "done"
                     : status == session::PoseStatus::kSkipped ? "skipped"
                                                               : "pending";
  if (status == session::PoseStatus::kPending) {
    log_store_error(store_.delete_pose_windows(session_id, pose_index), "redo pose");
  }
  log_store_error(store_.set_pose_status(session_id, pose_index, text), "pose status");
}

void CalibdService::on_outcome(const std::string& session_id, const session::DeviceOutcome& outcome) {
  auto s = find_session(session_id);
  const json j = s ? s->outcome_json(outcome) : json{{"id", outcome.id}, {"serial", outcome.serial}};
  log_store_error(store_.put_result(session_id, outcome.serial, j), "result");
}

void CalibdService::on_flash_write(const std::string& session_id, const std::string& serial, std::uint32_t uid,
                                   std::optional<std::uint32_t> old_generation,
                                   std::optional<std::uint32_t> new_generation, const std::string& error) {
  log_store_error(store_.add_flash_write({session_id, serial, uid, now_s(), old_generation, new_generation, error}),
                  "flash write audit");
}

void CalibdService::on_state(const std::string& session_id, session::SessionState state, double wall_s) {
  std::optional<double> wall;
  if (session::is_terminal(state)) wall = wall_s;
  log_store_error(store_.set_session_state(session_id, std::string(session::state_name(state)), wall),
                  "session state");
}

// ---------------------------------------------------------------- devices

json CalibdService::device_json(const pool::PoolDevice& d) const {
  const auto& ident = d.device->identity();
  std::string state = "streaming";
  json session_id = nullptr;
  if (auto s = active_session_of(d.serial)) {
    session_id = s->id();
    const auto st = s->state();
    state = st == session::SessionState::kPaused                                                  ? "paused"
            : st == session::SessionState::kWriting || st == session::SessionState::kVerifying ? "writing"
                                                                                                : "in_session";
  }
  if (direct_writes_.contains(d.serial)) state = "writing";
  if (d.device->gone()) state = "gone";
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
          {"session", session_id}};
}

void CalibdService::list_devices(const VarlinkCall&, ReplyPtr reply) {
  json list = json::array();
  std::set<std::string> seen;
  if (pool_ != nullptr) {
    for (const auto& [serial, d] : pool_->devices()) {
      list.push_back(device_json(d));
      seen.insert(serial);
    }
  }
  // Known but not connected: gone, or paused when a session waits for it.
  if (auto rows = store_.devices()) {
    for (const auto& row : *rows) {
      if (seen.contains(row.serial)) continue;
      auto s = active_session_of(row.serial);
      json caps = caps_json(drivers::Capabilities{});
      list.push_back({{"id", row.id},
                      {"serial", row.serial},
                      {"family", row.family},
                      {"vendor", row.vendor},
                      {"model", row.model},
                      {"firmware", row.firmware},
                      {"transport", row.transport},
                      {"state", s ? "paused" : "gone"},
                      {"capabilities", caps},
                      {"stats", stats_json(drivers::StreamStats{})},
                      {"session", s ? json(s->id()) : json(nullptr)}});
    }
  }
  reply->reply({{"devices", list}});
}

void CalibdService::describe_device(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "id", id, reply)) return;
  const auto* d = pool_ ? pool_->find(id) : nullptr;
  if (d == nullptr) {
    reply_missing_device(reply, id);
    return;
  }
  json dev = device_json(*d);
  auto device = d->device;
  auto target = std::make_shared<flash::DeviceCommitTarget>(d->device);
  executor_.submit([target, dev, reply]() -> runtime::Continuation {
    auto info = target->read();
    json cal = info ? flash::calibration_json(*info) : json(nullptr);
    return [reply, dev, cal]() { reply->reply({{"device", dev}, {"calibration", cal}}); };
  });
}

void CalibdService::read_calibration(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "device", id, reply)) return;
  const auto* d = pool_ ? pool_->find(id) : nullptr;
  if (d == nullptr) {
    reply_missing_device(reply, id);
    return;
  }
  auto target = std::make_shared<flash::DeviceCommitTarget>(d->device);
  executor_.submit([target, reply, id]() -> runtime::Continuation {
    auto info = target->read();
    if (!info) {
      const Error e = info.error();
      return [reply, e, id]() {
        if (e.code == ErrorCode::kTimeout) {
          reply->error(kErrTimeout, {{"id", id}, {"step", "read"}});
        } else if (e.code == ErrorCode::kDeviceGone) {
          reply->error(kErrGone, {{"id", id}});
        } else {
          reply->error(kErrUnsupported, {{"id", id}, {"reason", error_text(e)}});
        }
      };
    }
    json cal = flash::calibration_json(*info);
    return [reply, cal]() { reply->reply({{"calibration", cal}}); };
  });
}

// ---------------------------------------------------------------- sessions: methods

void CalibdService::start_session(const VarlinkCall& call, ReplyPtr reply) {
  const json& p = call.parameters;
  if (!p.contains("devices") || !p["devices"].is_array() || p["devices"].empty()) {
    invalid(reply, "devices", "a non-empty array of device ids");
    return;
  }
  auto decoded = session::decode_options(p, options_.defaults, session::OptionsSource::kRequest);
  if (!decoded) {
    invalid(reply, decoded.error().parameter, decoded.error().reason);
    return;
  }
  session::SessionOptions o = std::move(*decoded);
  o.uid = call.peer.uid;
  if (o.write && !call.peer_is_admin) {
    reply->error(kErrPermissionDenied, {{"method", "io.calibd.StartSession (write: true)"}, {"uid", call.peer.uid}});
    return;
  }
  std::vector<session::SlotSpec> slots;
  std::vector<std::shared_ptr<drivers::Device>> devices;
  std::set<std::string> unique;
  for (const auto& item : p["devices"]) {
    if (!item.is_string()) {
      invalid(reply, "devices", "device ids are strings");
      return;
    }
    const auto id = item.get<std::string>();
    const auto* d = pool_ ? pool_->find(id) : nullptr;
    if (d == nullptr) {
      reply_missing_device(reply, id);
      return;
    }
    if (!unique.insert(d->serial).second) {
      invalid(reply, "devices", "device " + id + " is listed twice");
      return;
    }
    if (auto busy = active_session_of(d->serial)) {
      reply->error(kErrBusy, {{"id", d->id}, {"session", busy->id()}});
      return;
    }
    if (direct_writes_.contains(d->serial)) {
      reply->error(kErrBusy, {{"id", d->id}, {"session", nullptr}});
      return;
    }
    if (o.write && !d->device->capabilities().flash_calibration) {
      reply->error(kErrUnsupported, {{"id", d->id}, {"reason", "the device has no flash calibration"}});
      return;
    }
    slots.push_back({d->id, d->serial});
    devices.push_back(d->device);
  }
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
  if (auto ok = store_.create_session(row); !ok) {
    reply->error(kErrInternal, {{"message", "store: " + ok.error().message}});
    return;
  }
  json poses = json::array();
  for (const auto& pose : o.plan) {
    poses.push_back({{"gravity", {pose.up.x(), pose.up.y(), pose.up.z()}}, {"label", pose.label}});
  }
  const auto count = o.plan.size();
  auto s = make_session(id, std::move(o), std::move(slots));
  for (std::size_t i = 0; i < devices.size(); ++i) s->attach(s->serials()[i], devices[i]);
  spdlog::info("session {} started by uid {} on {} device(s)", id, call.peer.uid, devices.size());
  reply->reply({{"session", id}, {"pose_count", count}, {"poses", poses}});
  s->start();
}

void CalibdService::subscribe(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return;
  std::optional<std::int64_t> from;
  if (!get_opt(call.parameters, "from_seq", from, reply)) return;
  auto row = store_.session(id);
  if (!row || !*row) {
    reply->error(kErrSessionNotFound, {{"session", id}});
    return;
  }
  auto events = store_.events(id, static_cast<std::uint64_t>(std::max<std::int64_t>(0, from.value_or(0))));
  if (!events) {
    reply->error(kErrInternal, {{"message", events.error().message}});
    return;
  }
  if (!call.more) {
    // Without "more" a client gets the latest event only.
    if (events->empty()) {
      reply->error(kErrWrongState, {{"session", id}, {"state", (*row)->state}, {"reason", "no events yet"}});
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
  auto s = find_session(id);
  if (!s || session::is_terminal(s->state())) {
    // Finished in an earlier run without a stored "finished" event (e.g. marked failed).
    json ev = {{"session", id}, {"seq", events->empty() ? from.value_or(0) : events->back().value("seq", 0)},
               {"state", (*row)->state}, {"type", "finished"}, {"time_s", now_s()}};
    reply->reply({{"event", ev}}, false);
    return;
  }
  const auto token = next_token_++;
  subscribers_[id].push_back({token, reply});
  std::weak_ptr<bool> alive = alive_;
  reply->on_close([this, alive, id, token] {
    if (alive.expired()) return;
    auto it = subscribers_.find(id);
    if (it == subscribers_.end()) return;
    std::erase_if(it->second, [token](const Subscriber& s) { return s.token == token; });
  });
}

namespace {
void reply_session_error(const std::shared_ptr<VarlinkReply>& reply, const session::Session& s, const Error& e) {
  if (e.code == ErrorCode::kInvalidArgument) {
    invalid(reply, "pose_index", e.message);
  } else {
    reply->error(kErrWrongState, {{"session", s.id()}, {"state", session::state_name(s.state())}, {"reason", e.message}});
  }
}
}  // namespace

std::shared_ptr<session::Session> CalibdService::pose_call_session(const VarlinkCall& call, const ReplyPtr& reply,
                                                                 std::optional<int>& pose,
                                                                 bool pose_required) const {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return nullptr;
  if (!get_opt(call.parameters, "pose_index", pose, reply)) return nullptr;
  auto s = find_session(id);
  if (!s) {
    reply->error(kErrSessionNotFound, {{"session", id}});
    return nullptr;
  }
  if (pose_required && !pose) {
    reply->error(kErrInvalidParameter, {{"parameter", "pose_index"}});
    return nullptr;
  }
  return s;
}

void CalibdService::confirm_pose(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<int> pose;
  auto s = pose_call_session(call, reply, pose, false);
  if (!s) return;
  if (auto ok = s->confirm(pose); !ok) {
    reply_session_error(reply, *s, ok.error());
    return;
  }
  reply->reply(json::object());
}

void CalibdService::skip_pose(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<int> pose;
  auto s = pose_call_session(call, reply, pose, true);
  if (!s) return;
  reply->reply(json::object());  // answer first: the skip may complete the plan and start solving
  if (auto ok = s->skip(*pose); !ok) spdlog::warn("SkipPose {}: {}", s->id(), ok.error().message);
}

void CalibdService::redo_pose(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<int> pose;
  auto s = pose_call_session(call, reply, pose, true);
  if (!s) return;
  if (auto ok = s->redo(*pose); !ok) {
    reply_session_error(reply, *s, ok.error());
    return;
  }
  reply->reply(json::object());
}

void CalibdService::abort_session(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return;
  auto s = find_session(id);
  if (!s) {
    auto row = store_.session(id);
    if (row && *row && !session::is_terminal(session::parse_state((*row)->state).value_or(session::SessionState::kDone))) {
      log_store_error(store_.set_session_state(id, "aborted", std::nullopt), "abort");
      reply->reply(json::object());
      return;
    }
    reply->error(kErrSessionNotFound, {{"session", id}});
    return;
  }
  if (session::is_terminal(s->state())) {
    reply->error(kErrWrongState,
                 {{"session", id}, {"state", session::state_name(s->state())}, {"reason", "the session has ended"}});
    return;
  }
  s->abort();
  reply->reply(json::object());
}

void CalibdService::get_result(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  if (!get_string(call.parameters, "session", id, reply)) return;
  if (auto s = find_session(id)) {
    json devices = json::array();
    for (const auto& o : s->outcomes()) devices.push_back(s->outcome_json(o));
    auto wall = s->wall_s();
    reply->reply({{"session", id},
                  {"state", session::state_name(s->state())},
                  {"wall_s", wall ? json(*wall) : json(nullptr)},
                  {"devices", devices}});
    return;
  }
  auto row = store_.session(id);
  if (!row || !*row) {
    reply->error(kErrSessionNotFound, {{"session", id}});
    return;
  }
  auto results = store_.results(id);
  json devices = json::array();
  for (std::size_t i = 0; i < (*row)->serials.size(); ++i) {
    const auto& serial = (*row)->serials[i];
    json entry = {{"id", (*row)->ids[i]}, {"serial", serial}, {"result", nullptr}, {"written", false},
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
                {"devices", devices}});
}

void CalibdService::list_sessions(const VarlinkCall& call, ReplyPtr reply) {
  std::optional<std::string> state;
  std::optional<int> limit;
  if (!get_opt(call.parameters, "state", state, reply) || !get_opt(call.parameters, "limit", limit, reply)) return;
  auto rows = store_.sessions(state.value_or(""), std::clamp(limit.value_or(100), 1, 10000));
  if (!rows) {
    reply->error(kErrInternal, {{"message", rows.error().message}});
    return;
  }
  json list = json::array();
  for (const auto& r : *rows) {
    int done = 0;
    if (auto ps = store_.pose_status(r.id)) {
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
                    {"wall_s", r.wall_s ? json(*r.wall_s) : json(nullptr)}});
  }
  reply->reply({{"sessions", list}});
}

// ---------------------------------------------------------------- direct flash write

void CalibdService::write_calibration(const VarlinkCall& call, ReplyPtr reply) {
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
  const auto* d = pool_ ? pool_->find(id) : nullptr;
  if (d == nullptr) {
    reply_missing_device(reply, id);
    return;
  }
  if (auto busy = active_session_of(d->serial)) {
    reply->error(kErrBusy, {{"id", d->id}, {"session", busy->id()}});
    return;
  }
  if (direct_writes_.contains(d->serial)) {
    reply->error(kErrBusy, {{"id", d->id}, {"session", nullptr}});
    return;
  }
  const auto& caps = d->device->capabilities();
  if (!caps.flash_calibration) {
    reply->error(kErrUnsupported, {{"id", d->id}, {"reason", "the device has no flash calibration"}});
    return;
  }
  auto value = flash::calibration_from_result(*result, static_cast<std::uint64_t>(now_s()));
  if (!value) {
    invalid(reply, "calibration", value.error().message);
    return;
  }
  flash::CommitRequest request;
  request.value = std::move(*value);
  request.result = *result;
  request.verify.enabled = verify.value_or(true);
  request.verify.rate_hz = caps.rate_hz > 0 ? caps.rate_hz : 100.0;
  request.verify.verify_s = options_.defaults.verify_s;
  request.verify.block_s = options_.defaults.block_s;
  request.verify.still_factor = options_.defaults.thresholds.still_factor;
  request.verify.still_ceiling_mps2 = options_.defaults.thresholds.still_threshold_mps2;
  request.verify.timeout_s = options_.defaults.verify_timeout_s;
  const std::string serial = d->serial;
  const std::uint32_t uid = call.peer.uid;
  std::weak_ptr<bool> alive = alive_;
  flash::CommitCallbacks callbacks;
  callbacks.now_s = now_s;
  callbacks.audit = [this, alive, serial, uid](const flash::AuditEntry& a) {
    if (!alive.expired()) on_flash_write("", serial, uid, a.old_generation, a.new_generation, a.text);
  };
  callbacks.done = [this, alive, serial, id, reply](const flash::CommitOutcome& o) {
    if (!alive.expired()) finish_direct_write(serial, id, reply, o);
  };
  auto flow = std::make_shared<flash::CommitFlow>(std::make_shared<flash::DeviceCommitTarget>(d->device), executor_,
                                                  std::move(request), std::move(callbacks));
  direct_writes_[serial] = flow;
  flow->start();
}

void CalibdService::finish_direct_write(const std::string& serial, const std::string& id, const ReplyPtr& reply,
                                        const flash::CommitOutcome& o) {
  direct_writes_.erase(serial);
  const json prev = o.previous_generation ? json(*o.previous_generation) : json(nullptr);
  if (o.ok()) {
    if (!o.note.empty()) spdlog::warn("WriteCalibration {}: {}", serial, o.note);
    reply->reply({{"generation", *o.written_generation}, {"previous_generation", prev}, {"verified", o.verified}});
    return;
  }
  const auto& f = *o.failure;
  spdlog::warn("WriteCalibration {}: {}", serial, o.error_text());
  if (f.step == flash::CommitStep::kVerify && f.check) {
    reply->error(kErrVerifyFailed, {{"device", id},
                                    {"norm_error_mps2", f.check->error_mps2},
                                    {"tolerance_mps2", f.check->tolerance_mps2},
                                    {"reason", o.reason_text()},
                                    {"generation_kept", o.active_generation ? json(*o.active_generation) : json(nullptr)}});
  } else if (f.step == flash::CommitStep::kVerify) {  // no verdict: timeout, unplug
    reply->error(kErrTimeout, {{"id", id}, {"step", o.error_text()}});
  } else {
    reply->error(kErrWriteFailed,
                 {{"device", id},
                  {"step", std::string(flash::step_name(f.step))},
                  {"reason", o.reason_text()},
                  {"generation_kept", o.active_generation ? json(*o.active_generation) : json(nullptr)}});
  }
}

// ---------------------------------------------------------------- export

Result<json> CalibdService::export_json(const std::string& id) {
  auto row = store_.session(id);
  if (!row) return std::unexpected(row.error());
  if (!*row) return fail(ErrorCode::kNotFound, id);
  auto windows = store_.pose_windows(id);
  if (!windows) return std::unexpected(windows.error());
  auto status = store_.pose_status(id);
  if (!status) return std::unexpected(status.error());
  auto results = store_.results(id);
  if (!results) return std::unexpected(results.error());
  auto events = store_.events(id, 0);
  if (!events) return std::unexpected(events.error());
  const json& opts = (*row)->options;
  json poses = json::array();
  const json plan = opts.value("poses", json::array());
  for (std::size_t i = 0; i < plan.size(); ++i) {
    json p = {{"index", i}, {"label", plan[i].value("label", "")}, {"gravity", plan[i].value("up", json::array())}};
    auto st = status->find(static_cast<int>(i));
    p["status"] = st == status->end() ? "pending" : st->second;
    json devs = json::object();
    for (const auto& [serial, by_pose] : *windows) {
      auto w = by_pose.find(static_cast<int>(i));
      if (w == by_pose.end()) continue;
      const auto& win = w->second;
      json cov = json::array();
      for (int r = 0; r < 3; ++r) cov.push_back({win.cov(r, 0), win.cov(r, 1), win.cov(r, 2)});
      devs[serial] = {{"mean", {win.mean.x(), win.mean.y(), win.mean.z()}},
                      {"cov", cov},
                      {"n", win.n},
                      {"temp_c", std::isfinite(win.temp_c) ? json(win.temp_c) : json(nullptr)},
                      {"t_start_s", win.t_start_s},
                      {"t_end_s", win.t_end_s}};
    }
    p["devices"] = devs;
    poses.push_back(p);
  }
  return json{{"session", id},
              {"state", (*row)->state},
              {"created_s", (*row)->created_s},
              {"wall_s", (*row)->wall_s ? json(*(*row)->wall_s) : json(nullptr)},
              {"devices", (*row)->ids},
              {"options", opts},
              {"poses", poses},
              {"results", *results},
              {"events", *events}};
}

void CalibdService::export_session(const VarlinkCall& call, ReplyPtr reply) {
  std::string id;
  std::string format;
  if (!get_string(call.parameters, "session", id, reply) || !get_string(call.parameters, "format", format, reply)) {
    return;
  }
  if (format != "json" && format != "yaml" && format != "csv") {
    invalid(reply, "format", "json, yaml or csv");
    return;
  }
  auto data = export_json(id);
  if (!data) {
    if (data.error().code == ErrorCode::kNotFound) {
      reply->error(kErrSessionNotFound, {{"session", id}});
    } else {
      reply->error(kErrInternal, {{"message", data.error().message}});
    }
    return;
  }
  std::string content;
  if (format == "json") {
    content = data->dump(2);
  } else if (format == "yaml") {
    std::ostringstream out;
    out << "# calibd session export\n";
    for (const auto& [k, v] : data->items()) {
      out << json(k).dump() << ":";
      if (v.is_structured() && !v.empty()) {
        to_yaml(v, out, 2);
      } else {
        out << " " << (v.is_structured() ? (v.is_array() ? "[]" : "{}") : v.dump()) << "\n";
      }
    }
    content = out.str();
  } else {
    // One row per device and pose window: the raw material of the solve.
    std::ostringstream out;
    out << "session,serial,pose,label,status,mean_x,mean_y,mean_z,var_x,var_y,var_z,n,temp_c,t_start_s,t_end_s\n";
    for (const auto& pose : (*data)["poses"]) {
      for (const auto& [serial, w] : pose["devices"].items()) {
        std::string label = pose["label"].get<std::string>();
        std::string quoted = "\"";
        for (char c : label) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
        quoted += "\"";
        out << id << ',' << serial << ',' << pose["index"].get<int>() << ',' << quoted << ','
            << pose["status"].get<std::string>() << ',' << w["mean"][0].dump() << ',' << w["mean"][1].dump() << ','
            << w["mean"][2].dump() << ',' << w["cov"][0][0].dump() << ',' << w["cov"][1][1].dump() << ','
            << w["cov"][2][2].dump() << ',' << w["n"].dump() << ',' << (w["temp_c"].is_null() ? "" : w["temp_c"].dump())
            << ',' << w["t_start_s"].dump() << ',' << w["t_end_s"].dump() << '\n';
      }
    }
    content = out.str();
  }
  reply->reply({{"format", format}, {"content", content}});
}

}  // namespace calib::control
