// SPDX-License-Identifier: MIT
// Export document and renderers (see session_export.hpp).
#include "session_export.hpp"

#include <yaml-cpp/yaml.h>

#include <cmath>
#include <sstream>

namespace calib::service {
namespace {

using nlohmann::json;

void emit_yaml(YAML::Emitter& out, const json& j) {
  if (j.is_object()) {
    out << YAML::BeginMap;
    for (const auto& [k, v] : j.items()) {
      out << YAML::Key << YAML::DoubleQuoted << k << YAML::Value;
      emit_yaml(out, v);
    }
    out << YAML::EndMap;
  } else if (j.is_array()) {
    out << YAML::BeginSeq;
    for (const auto& v : j) emit_yaml(out, v);
    out << YAML::EndSeq;
  } else if (j.is_string()) {
    out << YAML::DoubleQuoted << j.get<std::string>();
  } else if (j.is_null()) {
    out << YAML::Null;
  } else {
    out << j.dump();  // numbers and booleans exactly as in the JSON form
  }
}

std::string csv_quoted(const std::string& s) {
  std::string q = "\"";
  for (char c : s) q += c == '"' ? std::string("\"\"") : std::string(1, c);
  return q + "\"";
}

// The outcome JSON of `serial` in the document, or null.
const json* device_result(const json& doc, const std::string& serial) {
  for (const auto& r : doc["results"]) {
    if (r.value("serial", "") == serial && r.contains("result") && r["result"].is_object()) return &r["result"];
  }
  return nullptr;
}

constexpr const char* kCsvPoseColumns =
    "session,serial,pose,label,status,mean_x,mean_y,mean_z,var_x,var_y,var_z,n,temp_c,t_start_s,t_end_s";

// model,method,accepted,K00..K22,K00_std..K22_std,b0..b2,b0_std..b2_std
std::string csv_parameter_columns() {
  std::string cols = ",model,method,accepted";
  for (const char* suffix : {"", "_std"}) {
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 3; ++c) cols += ",K" + std::to_string(r) + std::to_string(c) + suffix;
    }
  }
  for (const char* suffix : {"", "_std"}) {
    for (int i = 0; i < 3; ++i) cols += ",b" + std::to_string(i) + suffix;
  }
  return cols;
}

// The parameter cells of one device's row; empty cells when it has no result.
std::string csv_parameter_cells(const json* result) {
  if (result == nullptr) return std::string(3 + 18 + 6, ',');
  const json& r = *result;
  std::string cells =
      "," + r.value("model", "") + "," + r.value("method", "") + "," + (r.value("accepted", false) ? "true" : "false");
  for (const char* key : {"matrix", "matrix_std"}) {
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) cells += "," + r.at(key).at(i).at(j).dump();
    }
  }
  for (const char* key : {"bias", "bias_std"}) {
    for (int i = 0; i < 3; ++i) cells += "," + r.at(key).at(i).dump();
  }
  return cells;
}

std::string csv(const json& doc) {
  std::ostringstream out;
  out << kCsvPoseColumns << csv_parameter_columns() << "\n";
  const std::string id = doc["session"].get<std::string>();
  for (const auto& pose : doc["poses"]) {
    for (const auto& [serial, w] : pose["devices"].items()) {
      out << id << ',' << serial << ',' << pose["index"].get<int>() << ','
          << csv_quoted(pose["label"].get<std::string>()) << ',' << pose["status"].get<std::string>() << ','
          << w["mean"][0].dump() << ',' << w["mean"][1].dump() << ',' << w["mean"][2].dump() << ','
          << w["cov"][0][0].dump() << ',' << w["cov"][1][1].dump() << ',' << w["cov"][2][2].dump() << ','
          << w["n"].dump() << ',' << (w["temp_c"].is_null() ? "" : w["temp_c"].dump()) << ',' << w["t_start_s"].dump()
          << ',' << w["t_end_s"].dump() << csv_parameter_cells(device_result(doc, serial)) << '\n';
    }
  }
  return out.str();
}

// The document without its progress events (they only say how far a collection got, once a
// second; a 12-pose session has hundreds), and how many went.
json without_progress_events(const json& doc) {
  json out = doc;
  json kept = json::array();
  int omitted = 0;
  for (const auto& e : doc.value("events", json::array())) {
    if (e.is_object() && e.value("type", "") == "progress") {
      ++omitted;
    } else {
      kept.push_back(e);
    }
  }
  out["events"] = std::move(kept);
  out["progress_events_omitted"] = omitted;
  return out;
}

}  // namespace

json export_document(const ExportInput& in) {
  const json& opts = in.session.options;
  json poses = json::array();
  const json plan = opts.value("poses", json::array());
  for (std::size_t i = 0; i < plan.size(); ++i) {
    json p = {{"index", i}, {"label", plan[i].value("label", "")}, {"gravity", plan[i].value("up", json::array())}};
    auto st = in.pose_status.find(static_cast<int>(i));
    p["status"] = st == in.pose_status.end() ? "pending" : st->second;
    json devs = json::object();
    for (const auto& [serial, by_pose] : in.windows) {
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
  return json{{"session", in.session.id},
              {"state", in.session.state},
              {"created_s", in.session.created_s},
              {"wall_s", in.session.wall_s ? json(*in.session.wall_s) : json(nullptr)},
              {"devices", in.session.ids},
              {"options", opts},
              {"poses", poses},
              {"results", in.results},
              {"events", in.events},
              {"nominal_units_per_g", in.units_per_g}};
}

std::string render_samples_csv(const std::string& session, const std::map<std::string, std::map<int, json>>& samples) {
  std::ostringstream out;
  out << "session,serial,pose,t_us,x,y,z,temp_c\n";
  for (const auto& [serial, by_pose] : samples) {
    for (const auto& [pose, rows] : by_pose) {
      for (const auto& r : rows) {
        out << session << ',' << serial << ',' << pose;
        for (std::size_t i = 0; i < 4; ++i) out << ',' << r.at(i).dump();
        out << ',' << (r.size() > 4 && !r[4].is_null() ? r[4].dump() : "") << '\n';
      }
    }
  }
  return out.str();
}

bool is_export_format(const std::string& format) {
  for (const char* f : kExportFormats) {
    if (format == f) return true;
  }
  return false;
}

Result<std::string> render_export(const json& doc, const std::string& format) {
  if (format == "json") return doc.dump(2);
  if (format == "csv") return csv(doc);
  if (format == "kalibr") return render_kalibr(doc);
  if (format == "yaml") {
    YAML::Emitter out;
    out << YAML::Comment("calibd session export (progress events omitted)") << YAML::Newline;
    emit_yaml(out, without_progress_events(doc));
    if (!out.good()) return fail(ErrorCode::kInternal, "yaml: " + out.GetLastError());
    return std::string(out.c_str()) + "\n";
  }
  return fail(ErrorCode::kInvalidArgument, "json, yaml, csv or kalibr");
}

}  // namespace calib::service
