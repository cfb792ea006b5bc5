// SPDX-License-Identifier: MIT
// The report page (see report_html.hpp): identity and traceability, one section per device
// (report_device.cpp), the stillness trace and the operator-relevant events.
#include "report_html.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <ctime>
#include <limits>
#include <map>

#include "report_device.hpp"
#include "report_svg.hpp"

namespace calib::calibctl::report {
namespace {

using nlohmann::json;

constexpr const char* kStyle = R"css(
body { font-family: sans-serif; margin: 24px; color: #222; max-width: 1150px; }
h1 { font-size: 22px; } h2 { font-size: 18px; border-bottom: 1px solid #ccc; } h3 { font-size: 15px; }
table { border-collapse: collapse; margin: 8px 0 16px; }
td, th { border: 1px solid #ccc; padding: 3px 8px; font-size: 13px; text-align: left; vertical-align: middle; }
th { background: #f0f0f0; } td.num { text-align: right; font-family: monospace; }
.verdict { font-size: 20px; font-weight: bold; } .accepted { color: #1f7a35; } .rejected { color: #b42318; }
li.reason { color: #b42318; } li.warning { color: #8a6100; }
.plots svg { display: block; margin: 8px 0; border: 1px solid #eee; }
)css";

std::string row(const std::string& name, const std::string& value_html) {
  return fmt::format("<tr><th>{}</th><td>{}</td></tr>", name, value_html);
}

// min..max of the pose windows' temperatures, or why there is none.
std::string temperatures(const json& doc) {
  double lo = std::numeric_limits<double>::infinity();
  double hi = -std::numeric_limits<double>::infinity();
  for (const auto& pose : doc.value("poses", json::array())) {
    const json devices = pose.value("devices", json::object());
    for (const auto& [serial, w] : devices.items()) {
      const json t = w.value("temp_c", json());
      if (!t.is_number()) continue;
      lo = std::min(lo, t.get<double>());
      hi = std::max(hi, t.get<double>());
    }
  }
  if (!std::isfinite(lo)) return "not reported by the device(s)";
  return fmt::format("{:.2f} … {:.2f} °C (pose window means)", lo, hi);
}

// The time the session finished: its finished event, else created + wall.
std::string finished_time(const json& doc) {
  for (const auto& e : doc.value("events", json::array())) {
    if (e.value("type", "") == "finished") return utc_time(e.value("time_s", 0.0));
  }
  const json wall = doc.value("wall_s", json());
  if (wall.is_number()) return utc_time(doc.value("created_s", 0.0) + wall.get<double>());
  return "not finished";
}

std::string identity_table(const json& in) {
  const json& doc = in.at("export");
  const json opts = doc.value("options", json::object());
  const json software = in.value("software", json::object());
  const json op = in.value("operator", json::object());
  // g and its source as the solver used them (the first result), else as the session asked.
  json g = opts.value("g_mps2", json());
  std::string g_source = field_text(opts, "g_source");
  for (const auto& o : doc.value("results", json::array())) {
    if (o.contains("result") && o["result"].is_object()) {
      g = o["result"].value("g_mps2", g);
      g_source = field_text(o["result"], "g_source");
      break;
    }
  }
  const std::map<std::string, std::string> g_sources = {
      {"default", "default: standard gravity 9.80665, not the local value"},
      {"given", "given by the operator"},
      {"wgs84", "WGS-84 normal gravity from latitude and height"}};
  const auto gs = g_sources.find(g_source);
  std::string devices;
  for (const auto& d : doc.value("devices", json::array()))
    devices += (devices.empty() ? "" : ", ") + d.get<std::string>();
  const std::string user = field_text(op, "user");
  const json wall = doc.value("wall_s", json());
  std::string s = "<table>";
  s += row("session", xml_escape(doc.value("session", "")));
  s += row("state", xml_escape(doc.value("state", "")));
  s += row("devices", xml_escape(devices));
  s += row("operator",
           xml_escape(fmt::format("uid {}{}", field_text(op, "uid"), user.empty() ? "" : " (" + user + ")")));
  s += row("started", utc_time(doc.value("created_s", 0.0)));
  s += row("finished", xml_escape(finished_time(doc)) +
                           (wall.is_number() ? fmt::format(" ({:.1f} s)", wall.get<double>()) : std::string()));
  s += row("plan, model, method",
           xml_escape(fmt::format("plan {} ({} poses), model {}, method {}", field_text(opts, "plan"),
                                  opts.value("poses", json::array()).size(), field_text(opts, "model"),
                                  field_text(opts, "method"))));
  s += row("g", xml_escape(fmt::format("{} m/s² — {}", value_text(g),
                                       gs != g_sources.end() ? gs->second : (g_source.empty() ? "?" : g_source))));
  s += row("tolerance", xml_escape(fmt::format("{} mg", sigma_text(opts.value("tolerance_mg", json())))));
  s += row("temperature", xml_escape(temperatures(doc)));
  s += row("write requested", opts.value("write", false) ? "yes" : "no");
  s += row("software",
           xml_escape(fmt::format("calibctl {}, calibd {} (the daemon answering now)", field_text(software, "calibctl"),
                                  software.value("calibd", json()).is_string() ? software["calibd"].get<std::string>()
                                                                               : std::string("unknown"))));
  s += row("report generated", utc_time(in.value("generated_s", 0.0)));
  return s + "</table>";
}

std::string stillness_block(const json& doc) {
  LinePlot plot{"stillness while collecting (stored progress events)",
                "s since the session started",
                "stillness (1 = still)",
                {},
                {},
                0.0,
                1.0};
  const double t0 = doc.value("created_s", 0.0);
  for (const auto& e : doc.value("events", json::array())) {
    if (e.value("type", "") != "progress" || !e.contains("prompt") || !e["prompt"].is_object()) continue;
    const json st = e["prompt"].value("stillness", json());
    if (!st.is_number()) continue;
    plot.x.push_back(e.value("time_s", t0) - t0);
    plot.y.push_back(st.get<double>());
  }
  if (plot.x.size() < 2) return "<p>The store holds no stillness trace for this session.</p>";
  return fmt::format(
      "<p>{} progress events (the store keeps about one per second of collection).</p><div class=\"plots\">{}</div>",
      plot.x.size(), svg_line(plot));
}

std::string events_block(const json& doc) {
  std::map<std::string, int> counts;
  std::string retries;
  int shown = 0;
  for (const auto& e : doc.value("events", json::array())) {
    const std::string type = e.value("type", "");
    ++counts[type];
    if (type == "retry" && e.contains("retry") && e["retry"].is_object() && shown < 20) {
      ++shown;
      retries +=
          fmt::format("<li>{} <code>{}</code> {}</li>", utc_time(e.value("time_s", 0.0)),
                      xml_escape(field_text(e["retry"], "reason")), xml_escape(field_text(e["retry"], "detail")));
    }
  }
  std::string s = "<p>Stored events:";
  for (const auto& [type, n] : counts) s += fmt::format(" {} {},", xml_escape(type), n);
  if (!counts.empty()) s.pop_back();
  s += ".</p>";
  if (!retries.empty()) s += "<ul>" + retries + "</ul>";
  return s;
}

}  // namespace

std::string utc_time(double epoch_s) {
  const std::time_t t = static_cast<std::time_t>(epoch_s);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%d %H:%M:%SZ", &tm);
  return buf;
}

std::string build_report_html(const json& input) {
  const json& doc = input.at("export");
  const json histories = input.value("histories", json::object());
  const std::string id = doc.value("session", "");
  std::string s = "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>";
  s += "calibd report " + xml_escape(id) + "</title><style>" + kStyle + "</style></head><body>";
  s += "<h1>Accelerometer calibration report — session " + xml_escape(id) + "</h1>";
  s += "<h2>Identity and traceability</h2>" + identity_table(input);
  const json results = doc.value("results", json::array());
  if (results.empty()) s += "<p>The session has no device outcome (it did not reach the solve).</p>";
  for (const auto& outcome : results) {
    s += device_section(outcome, histories.value(field_text(outcome, "serial"), json()), doc);
  }
  s += "<section><h2>Stillness trace</h2>" + stillness_block(doc) + "</section>";
  s += "<section><h2>Events</h2>" + events_block(doc) + "</section>";
  s += "</body></html>\n";
  return s;
}

}  // namespace calib::calibctl::report
