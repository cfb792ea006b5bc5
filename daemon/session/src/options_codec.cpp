// SPDX-License-Identifier: MIT
// Field table and validation of SessionOptions (see options_codec.hpp).
#include "calib/session/options_codec.hpp"

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <optional>
#include <utility>

#include "calib/solver/gravity.hpp"
#include "calib/solver/solve.hpp"

namespace calib::session {
namespace {

using nlohmann::json;
using Unexpected = std::unexpected<OptionsError>;

constexpr unsigned kConfig = 1U << static_cast<unsigned>(OptionsSource::kConfig);
constexpr unsigned kRequest = 1U << static_cast<unsigned>(OptionsSource::kRequest);
constexpr unsigned kStored = 1U << static_cast<unsigned>(OptionsSource::kStored);
constexpr unsigned kAll = kConfig | kRequest | kStored;

bool allowed(unsigned sources, OptionsSource s) {
  return (sources & (1U << static_cast<unsigned>(s))) != 0;
}

// A numeric field: where it lives, who may set it, its range (lo < v ≤ hi when open_lo).
struct NumberField {
  const char* name;
  double SessionOptions::*direct;
  double Thresholds::*threshold;
  double lo;
  double hi;
  bool open_lo;
  unsigned sources;
  const char* range_text;
};

constexpr std::array<NumberField, 12> kNumbers = {{
    {"collect_s", &SessionOptions::collect_s, nullptr, 0.0, 600.0, true, kAll, "must be in (0, 600] s"},
    {"verify_s", &SessionOptions::verify_s, nullptr, 0.0, 60.0, true, kConfig | kStored, "must be in (0, 60] s"},
    {"verify_timeout_s", &SessionOptions::verify_timeout_s, nullptr, 0.0, 3600.0, true, kConfig | kStored,
     "must be in (0, 3600] s"},
    {"block_s", &SessionOptions::block_s, nullptr, 0.01, 1.0, false, kConfig | kStored, "must be in [0.01, 1] s"},
    {"drift_k", &SessionOptions::drift_k, nullptr, 1.0, 100.0, false, kConfig | kStored, "must be in [1, 100]"},
    {"idle_timeout_s", &SessionOptions::idle_timeout_s, nullptr, 0.0, 604800.0, true, kAll, "must be in (0, 604800] s"},
    {"still_factor", nullptr, &Thresholds::still_factor, 1.0, 100.0, false, kAll, "out of range"},
    {"still_threshold_mps2", nullptr, &Thresholds::still_threshold_mps2, 1e-5, 10.0, false, kAll, "out of range"},
    {"still_threshold_max_mps2", nullptr, &Thresholds::still_threshold_max_mps2, 1e-5, 10.0, false, kAll,
     "out of range"},
    {"still_s", nullptr, &Thresholds::still_s, 0.0, 60.0, false, kAll, "out of range"},
    {"pose_tolerance_deg", nullptr, &Thresholds::pose_tolerance_deg, 0.1, 60.0, false, kAll, "out of range"},
    {"pose_timeout_s", nullptr, &Thresholds::pose_timeout_s, 0.0, 86400.0, false, kAll, "out of range"},
}};

template <typename T>
std::expected<std::optional<T>, OptionsError> typed(const json& j, const std::string& name, const std::string& path) {
  auto it = j.find(name);
  if (it == j.end() || it->is_null()) return std::optional<T>{};
  if constexpr (std::is_same_v<T, double>) {
    if (!it->is_number()) return Unexpected(OptionsError{path, "expected a number"});
  } else if constexpr (std::is_same_v<T, bool>) {
    if (!it->is_boolean()) return Unexpected(OptionsError{path, "expected a bool"});
  } else if constexpr (std::is_same_v<T, std::string>) {
    if (!it->is_string()) return Unexpected(OptionsError{path, "expected a string"});
  } else {
    if (!it->is_number_integer()) return Unexpected(OptionsError{path, "expected an integer"});
  }
  return std::optional<T>(it->get<T>());
}

std::expected<void, OptionsError> number(const json& j, const NumberField& f, SessionOptions& o, OptionsSource src) {
  const bool threshold = f.threshold != nullptr;
  const json* where = &j;
  if (threshold) {
    auto t = j.find("thresholds");
    if (t == j.end() || t->is_null()) return {};
    if (!t->is_object()) return Unexpected(OptionsError{"thresholds", "expected an object"});
    where = &*t;
  }
  const std::string path = threshold ? std::string("thresholds.") + f.name : std::string(f.name);
  auto v = typed<double>(*where, f.name, path);
  if (!v) return Unexpected(v.error());
  if (!*v || !allowed(f.sources, src)) return {};
  const double x = **v;
  const bool ok = std::isfinite(x) && (f.open_lo ? x > f.lo : x >= f.lo) && x <= f.hi;
  if (!ok) return Unexpected(OptionsError{path, f.range_text});
  if (threshold) {
    o.thresholds.*f.threshold = x;
  } else {
    o.*f.direct = x;
  }
  return {};
}

std::expected<PosePlan, OptionsError> decode_plan(const json& j, const std::string& plan_name) {
  if (plan_name == "custom") {
    auto p = j.find("poses");
    if (p == j.end() || !p->is_array()) return Unexpected(OptionsError{"poses", "plan \"custom\" needs poses"});
    json poses = json::array();
    for (const auto& item : *p) {
      json q = item;
      if (item.is_object() && item.contains("gravity")) q["up"] = item["gravity"];  // request form
      poses.push_back(q);
    }
    auto custom = plan_from_json(poses);
    if (!custom) return Unexpected(OptionsError{"poses", custom.error().message});
    return *custom;
  }
  // The built-in plans have 1- or 2-digit names; longer digit runs must not overflow an int
  // (found by fuzz_options: "plan": "8888…" was signed-overflow UB).
  int count = -1;
  const bool digits = !plan_name.empty() && plan_name.size() <= 2 &&
                      std::all_of(plan_name.begin(), plan_name.end(),
                                  [](char c) { return std::isdigit(static_cast<unsigned char>(c)) != 0; });
  if (digits) count = std::stoi(plan_name);
  auto builtin = builtin_plan(count);
  if (!builtin || std::to_string(count) != plan_name) {
    return Unexpected(OptionsError{"plan", "must be \"6\", \"12\", \"18\", \"26\" or \"custom\""});
  }
  return *builtin;
}

}  // namespace

std::expected<SessionOptions, OptionsError> decode_options(const json& j, SessionOptions o, OptionsSource src) {
  if (!j.is_object()) return Unexpected(OptionsError{"options", "expected an object"});
  const bool request = src == OptionsSource::kRequest;
  const bool stored = src == OptionsSource::kStored;
  try {
    if (request || stored) {
      auto plan = typed<std::string>(j, "plan", "plan");
      if (!plan) return Unexpected(plan.error());
      const bool poses_given = j.contains("poses") && !j["poses"].is_null();
      if (*plan)
        o.plan_name = **plan;
      else if (poses_given)
        o.plan_name = "custom";
      if (*plan || poses_given || o.plan.empty()) {
        auto p = decode_plan(j, o.plan_name);
        if (!p) return Unexpected(p.error());
        o.plan = std::move(*p);
      }
      for (const char* key : {"model", "method"}) {
        auto v = typed<std::string>(j, key, key);
        if (!v) return Unexpected(v.error());
        if (*v) (std::string_view(key) == "model" ? o.model_text : o.method_text) = **v;
      }
      constexpr std::array<std::pair<const char*, bool SessionOptions::*>, 3> kFlags = {
          {{"write", &SessionOptions::write},
           {"verify", &SessionOptions::verify},
           {"detach", &SessionOptions::detach}}};
      for (const auto& [key, field] : kFlags) {
        auto v = typed<bool>(j, key, key);
        if (!v) return Unexpected(v.error());
        if (*v) o.*field = **v;
      }
    }
    if (stored) {
      auto uid = typed<std::uint32_t>(j, "uid", "uid");
      if (!uid) return Unexpected(uid.error());
      o.uid = uid->value_or(0U);
      auto robust = typed<bool>(j, "robust", "robust");
      if (!robust) return Unexpected(robust.error());
      o.solve.robust = robust->value_or(false);
    }
    auto g = typed<double>(j, "g_mps2", "g_mps2");
    if (!g) return Unexpected(g.error());
    if (*g) {
      if (!(**g > 9.7 && **g < 9.9)) {
        return Unexpected(OptionsError{"g_mps2", "must be a plausible local gravity (9.7 .. 9.9 m/s²)"});
      }
      o.solve.g_mps2 = **g;
      o.solve.g_source = stored ? j.value("g_source", std::string("given")) : "given";
    }
    if (request) {
      // Local gravity from the site: WGS-84 normal gravity at latitude (and height).
      auto lat = typed<double>(j, "latitude_deg", "latitude_deg");
      if (!lat) return Unexpected(lat.error());
      auto height = typed<double>(j, "height_m", "height_m");
      if (!height) return Unexpected(height.error());
      if (*lat && *g) return Unexpected(OptionsError{"latitude_deg", "give g_mps2 or latitude_deg, not both"});
      if (*height && !*lat) return Unexpected(OptionsError{"height_m", "needs latitude_deg"});
      if (*lat) {
        auto wgs = solver::wgs84_gravity_mps2(**lat, height->value_or(0.0));
        if (!wgs) return Unexpected(OptionsError{*height ? "height_m" : "latitude_deg", wgs.error().message});
        o.solve.g_mps2 = *wgs;
        o.solve.g_source = "wgs84";
      }
    }
    auto tolerance = typed<double>(j, "tolerance_mg", "tolerance_mg");
    if (!tolerance) return Unexpected(tolerance.error());
    if (*tolerance) {
      if (!(**tolerance > 0.0 && **tolerance <= 1000.0)) {
        return Unexpected(OptionsError{"tolerance_mg", "must be in (0, 1000] mg"});
      }
      o.solve.tolerance_mg = **tolerance;
    }
    for (const auto& f : kNumbers) {
      if (auto r = number(j, f, o, src); !r) return Unexpected(r.error());
    }
  } catch (const json::exception& e) {
    return Unexpected(OptionsError{"options", e.what()});
  }
  // Whole-object checks.
  const auto plus = o.model_text.find('+');
  const std::string base_model = o.model_text.substr(0, plus);
  const std::string ext = plus == std::string::npos ? "" : o.model_text.substr(plus);
  auto m = solver::parse_model(base_model);
  if (!m || (!ext.empty() && ext != "+t")) {
    return Unexpected(OptionsError{"model", m ? "unknown extension " + ext : m.error().message});
  }
  o.solve.model = *m;
  o.solve.temperature_terms = ext == "+t";
  auto meth = solver::parse_method(o.method_text);
  if (!meth) return Unexpected(OptionsError{"method", meth.error().message});
  o.solve.method = *meth;
  if (!solver::pair_is_valid(o.solve.model, o.solve.method, o.solve.temperature_terms)) {
    return Unexpected(OptionsError{"method", o.method_text + " cannot solve " + o.model_text});
  }
  if (o.plan.size() > 1 && o.thresholds.pose_tolerance_deg >= 0.5 * min_separation_deg(o.plan)) {
    return Unexpected(
        OptionsError{"thresholds.pose_tolerance_deg", "must be below half the smallest angle between plan poses"});
  }
  return o;
}

json encode_options(const SessionOptions& o) {
  return {
      {"plan", o.plan_name},
      {"poses", plan_to_json(o.plan)},
      {"model", o.model_text},
      {"method", o.method_text},
      {"g_mps2", o.solve.g_mps2},
      {"g_source", o.solve.g_source},
      {"temperature_terms", o.solve.temperature_terms},
      {"robust", o.solve.robust},
      {"tolerance_mg", o.solve.tolerance_mg},
      {"thresholds",
       {{"still_factor", o.thresholds.still_factor},
        {"still_threshold_mps2", o.thresholds.still_threshold_mps2},
        {"still_threshold_max_mps2", o.thresholds.still_threshold_max_mps2},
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
      {"detach", o.detach},
      {"idle_timeout_s", o.idle_timeout_s},
  };
}

}  // namespace calib::session
