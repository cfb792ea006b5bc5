// State names and the JSON form of SessionOptions (persisted with each session).
#include "calib/session/session_types.hpp"

#include <array>
#include <utility>

namespace calib::session {
namespace {
constexpr std::array<std::pair<SessionState, std::string_view>, 10> kStates = {{
    {SessionState::kStarting, "starting"},
    {SessionState::kWaitingStill, "waiting_still"},
    {SessionState::kCollecting, "collecting"},
    {SessionState::kSolving, "solving"},
    {SessionState::kWriting, "writing"},
    {SessionState::kVerifying, "verifying"},
    {SessionState::kDone, "done"},
    {SessionState::kAborted, "aborted"},
    {SessionState::kPaused, "paused"},
    {SessionState::kFailed, "failed"},
}};
}  // namespace

std::string_view state_name(SessionState s) noexcept {
  for (const auto& [st, name] : kStates) {
    if (st == s) return name;
  }
  return "failed";
}

Result<SessionState> parse_state(std::string_view name) {
  for (const auto& [st, n] : kStates) {
    if (n == name) return st;
  }
  return fail(ErrorCode::kInvalidArgument, "unknown session state: " + std::string(name));
}

bool is_terminal(SessionState s) noexcept {
  return s == SessionState::kDone || s == SessionState::kAborted || s == SessionState::kFailed;
}

nlohmann::json options_to_json(const SessionOptions& o) {
  return {
      {"plan", o.plan_name},
      {"poses", plan_to_json(o.plan)},
      {"model", o.model_text},
      {"method", o.method_text},
      {"g_mps2", o.solve.g_mps2},
      {"temperature_terms", o.solve.temperature_terms},
      {"robust", o.solve.robust},
      {"thresholds",
       {{"still_factor", o.thresholds.still_factor},
        {"still_threshold_mps2", o.thresholds.still_threshold_mps2},
        {"still_s", o.thresholds.still_s},
        {"pose_tolerance_deg", o.thresholds.pose_tolerance_deg},
        {"pose_timeout_s", o.thresholds.pose_timeout_s}}},
      {"collect_s", o.collect_s},
      {"write", o.write},
      {"verify", o.verify},
      {"verify_s", o.verify_s},
      {"verify_timeout_s", o.verify_timeout_s},
      {"block_s", o.block_s},
      {"drift_k", o.drift_k},
      {"uid", o.uid},
  };
}

Result<SessionOptions> options_from_json(const nlohmann::json& j) {
  try {
    SessionOptions o;
    o.plan_name = j.at("plan").get<std::string>();
    auto plan = plan_from_json(j.at("poses"));
    if (!plan) return std::unexpected(plan.error());
    o.plan = std::move(*plan);
    // Stored plans keep their labels; built-in hints are recomputed from the directions.
    if (o.plan_name != "custom") {
      auto builtin = builtin_plan(std::stoi(o.plan_name));
      if (builtin && builtin->size() == o.plan.size()) o.plan = std::move(*builtin);
    }
    o.model_text = j.at("model").get<std::string>();
    o.method_text = j.at("method").get<std::string>();
    auto model = solver::parse_model(o.model_text.substr(0, o.model_text.find('+')));
    if (!model) return std::unexpected(model.error());
    auto method = solver::parse_method(o.method_text);
    if (!method) return std::unexpected(method.error());
    o.solve.model = *model;
    o.solve.method = *method;
    o.solve.g_mps2 = j.at("g_mps2").get<double>();
    o.solve.temperature_terms = j.value("temperature_terms", false);
    o.solve.robust = j.value("robust", false);
    const auto& t = j.at("thresholds");
    o.thresholds.still_factor = t.at("still_factor").get<double>();
    o.thresholds.still_threshold_mps2 = t.at("still_threshold_mps2").get<double>();
    o.thresholds.still_s = t.at("still_s").get<double>();
    o.thresholds.pose_tolerance_deg = t.at("pose_tolerance_deg").get<double>();
    o.thresholds.pose_timeout_s = t.at("pose_timeout_s").get<double>();
    o.collect_s = j.at("collect_s").get<double>();
    o.write = j.at("write").get<bool>();
    o.verify = j.at("verify").get<bool>();
    o.verify_s = j.value("verify_s", o.verify_s);
    o.verify_timeout_s = j.value("verify_timeout_s", o.verify_timeout_s);
    o.block_s = j.value("block_s", o.block_s);
    o.drift_k = j.value("drift_k", o.drift_k);
    o.uid = j.value("uid", 0U);
    return o;
  } catch (const std::exception& e) {
    return fail(ErrorCode::kCorrupt, std::string("stored session options: ") + e.what());
  }
}

}  // namespace calib::session
