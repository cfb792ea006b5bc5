// SPDX-License-Identifier: MIT
// One device's part of the report page (see report_device.hpp).
#include "report_device.hpp"

#include <fmt/format.h>

#include <cmath>

#include "report_html.hpp"
#include "report_model.hpp"
#include "report_svg.hpp"

namespace calib::calibctl::report {
namespace {

using nlohmann::json;

constexpr double kMgPerMps2 = 1000.0 / 9.80665;

std::string reasons_list(const json& items, const char* css) {
  std::string s;
  for (const auto& r : items) {
    s += fmt::format("<li class=\"{}\"><code>{}</code> {}</li>", css, xml_escape(field_text(r, "code")),
                     xml_escape(field_text(r, "detail")));
  }
  return s;
}

std::string verdict_block(const json& outcome, const json& r) {
  std::string s;
  const std::string error = field_text(outcome, "error");
  if (!r.is_object()) {
    return fmt::format("<p class=\"verdict rejected\">NO RESULT</p><p>{}</p>",
                       xml_escape(error.empty() ? "the session has no result for this device" : error));
  }
  const bool accepted = r.value("accepted", false);
  s += fmt::format("<p class=\"verdict {}\">{}</p>", accepted ? "accepted" : "rejected",
                   accepted ? "ACCEPTED" : "REJECTED");
  s += fmt::format(
      "<p>Predicted output error {} mg (1σ, worst direction) against the tolerance {} mg; error floor σ<sub>p</sub> "
      "{} mg per pose; RMS ‖a‖−g before {} m/s², after {} m/s², leave-one-pose-out {} m/s².</p>",
      sigma_text(r.value("predicted_error_mg", json())), sigma_text(r.value("tolerance_mg", json())),
      sigma_text(r.value("error_floor_mg", json())), sigma_text(r.value("rms_norm_error_before", json())),
      sigma_text(r.value("rms_norm_error_after", json())), sigma_text(r.value("lopo_rms_mps2", json())));
  const json reasons = r.value("reasons", json::array());
  const json warnings = r.value("warnings", json::array());
  if (!reasons.empty() || !warnings.empty()) {
    s += "<ul>" + reasons_list(reasons, "reason") + reasons_list(warnings, "warning") + "</ul>";
  }
  if (!error.empty()) s += fmt::format("<p class=\"rejected\">{}</p>", xml_escape(error));
  return s;
}

std::string parameter_row(const std::string& name, const json& v, const json& sd, const json& bound) {
  std::string ratio = "—";
  if (sd.is_number() && bound.is_number() && bound.get<double>() > 0.0) {
    ratio = fmt::format("{:.2f}", sd.get<double>() / bound.get<double>());
  }
  return fmt::format(
      "<tr><td>{}</td><td class=\"num\">{}</td><td class=\"num\">± {}</td><td class=\"num\">{}</td>"
      "<td class=\"num\">{}</td></tr>",
      name, value_text(v), sigma_text(sd), sigma_text(bound), ratio);
}

std::string parameter_table(const json& r) {
  const json crlb = r.value("crlb", json::object());
  std::string s =
      "<table><tr><th>parameter</th><th>value</th><th>1σ</th><th>Cramér–Rao 1σ</th><th>1σ / bound</th></tr>";
  const json k = r.value("matrix", json());
  const json ks = r.value("matrix_std", json());
  const json kc = crlb.value("matrix", json());
  for (std::size_t row = 0; row < 3; ++row) {
    for (std::size_t col = 0; col < 3; ++col) {
      const json v = k.is_array() ? k[row][col] : json();
      const json sd = ks.is_array() ? ks[row][col] : json();
      if (v.is_number() && v.get<double>() == 0.0 && (!sd.is_number() || sd.get<double>() == 0.0)) continue;
      s += parameter_row(fmt::format("K<sub>{}{}</sub> (m/s² per unit)", row, col), v, sd,
                         kc.is_array() ? kc[row][col] : json());
    }
  }
  const auto vector_rows = [&](const char* key, const char* label, const char* unit) {
    const json v = r.value(key, json());
    if (!v.is_array()) return;
    const json sd = r.value(std::string(key) + "_std", json());
    const json bound = crlb.value(key, json());
    for (std::size_t i = 0; i < 3; ++i) {
      s += parameter_row(fmt::format("{}<sub>{}</sub> ({})", label, i, unit), v[i], sd.is_array() ? sd[i] : json(),
                         bound.is_array() ? bound[i] : json());
    }
  };
  vector_rows("bias", "b", "input units");
  vector_rows("quadratic", "q", "1/unit");
  vector_rows("bias_tc", "b<sub>T</sub>", "units/°C");
  vector_rows("scale_tc", "s<sub>T</sub>", "1/°C");
  s += "</table>";
  s += "<table><tr><th>derived</th><th>x / xy</th><th>y / xz</th><th>z / yz</th></tr>";
  for (const auto& [key, label] : {std::pair{"scale_factors", "scale factor (m/s² per unit)"},
                                   std::pair{"misalignment_deg", "non-orthogonality (°)"}}) {
    const json v = r.value(key, json());
    const json sd = r.value(std::string(key) + "_std", json());
    s += fmt::format("<tr><td>{}</td>", label);
    for (std::size_t i = 0; i < 3; ++i) {
      s += fmt::format("<td class=\"num\">{} ± {}</td>", value_text(v.is_array() ? v[i] : json()),
                       sigma_text(sd.is_array() ? sd[i] : json()));
    }
    s += "</tr>";
  }
  return s + "</table>";
}

std::string pose_plots(const json& r, const json& export_doc, const std::string& serial) {
  const json nominal = export_doc.value("nominal_units_per_g", json::object()).value(serial, json());
  const PoseAnalysis a = analyse_poses(r, export_doc, serial, nominal.is_number() ? nominal.get<double>() : 0.0);
  if (a.poses.empty()) return "<p>The result holds no poses.</p>";
  const std::string x_label = "pose (numbered as in the table below)";
  BarChart norm{"‖a‖ − g per pose, before and after calibration", "mg", {}, {}, x_label};
  BarChart axes{a.axis_residual_known ? "per-axis residual a − g·(plan direction)"
                                      : "per-axis residual (a − g·a/‖a‖: the norm error along a)",
                "mg",
                {},
                {},
                x_label};
  BarSeries before{"before (" + a.before_scale_source + ")", "#b0b0b0", {}};
  BarSeries after{"after", "#3163ce", {}};
  BarSeries ax[3] = {{"x", "#c82828", {}}, {"y", "#2ea043", {}}, {"z", "#3163ce", {}}};
  std::vector<ProjectedPoint> points;
  std::string rows;
  for (const auto& p : a.poses) {
    const std::string cat = fmt::format("{} {}", p.index + 1, p.label);
    norm.categories.push_back(std::to_string(p.index + 1));
    axes.categories.push_back(std::to_string(p.index + 1));
    before.values.push_back(p.before_mps2 * kMgPerMps2);
    after.values.push_back(p.after_mps2 * kMgPerMps2);
    for (int i = 0; i < 3; ++i) ax[i].values.push_back(p.axis_residual(i) * kMgPerMps2);
    points.push_back({equal_area(p.direction), p.after_mps2 * kMgPerMps2, cat});
    rows += fmt::format(
        "<tr><td>{}</td><td>{}</td><td class=\"num\">{:.6g}, {:.6g}, {:.6g}</td><td class=\"num\">{:.4g}</td>"
        "<td class=\"num\">{:.4g}</td><td>{}</td></tr>",
        p.index + 1, xml_escape(p.label), p.mean_units.x(), p.mean_units.y(), p.mean_units.z(),
        p.before_mps2 * kMgPerMps2, p.after_mps2 * kMgPerMps2, p.outlier ? "outlier" : "");
  }
  norm.series = {before, after};
  axes.series = {ax[0], ax[1], ax[2]};
  std::string s =
      "<div class=\"plots\">" + svg_bars(norm) + svg_bars(axes) +
      svg_projection("calibrated pose directions, equal-area projection, coloured by |‖a‖ − g|", points, "mg") +
      "</div>";
  s += "<table><tr><th>pose</th><th>label</th><th>mean (input units)</th><th>before mg</th><th>after mg</th><th></th>"
       "</tr>" +
       rows + "</table>";
  return s;
}

std::string flash_block(const json& outcome, const json& history, const std::string& session) {
  std::string s = "<table><tr><th>flash</th><th>time</th><th>uid</th><th>before</th><th>after</th><th>error</th></tr>";
  int writes = 0;
  const auto gen = [](const json& g) { return g.is_null() ? std::string("none") : g.dump(); };
  for (const auto& w : history.is_object() ? history.value("flash_writes", json::array()) : json::array()) {
    if (field_text(w, "session") != session) continue;
    ++writes;
    s += fmt::format("<tr><td>write</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td><td>{}</td></tr>",
                     utc_time(w.value("time_s", 0.0)), field_text(w, "uid"), gen(w.value("old_generation", json())),
                     gen(w.value("new_generation", json())), xml_escape(field_text(w, "error")));
  }
  if (writes == 0) {
    s += fmt::format(
        "<tr><td colspan=\"6\">not written by this session (written: {}); the device keeps its "
        "active generation</td></tr>",
        outcome.value("written", false) ? "true" : "false");
  }
  s += fmt::format("<tr><td>after the session</td><td colspan=\"5\">generation {} (verified: {})</td></tr></table>",
                   gen(outcome.value("generation", json())), outcome.value("verified", false) ? "yes" : "no");
  return s;
}

std::string drift_block(const json& history, const std::string& model, const std::string& session) {
  if (!history.is_object()) return "<p>No history of this device (DeviceHistory not available).</p>";
  const auto series = drift_series(history, model);
  if (series.empty() || series.front().values.size() < 2) {
    return fmt::format("<p>No earlier {} result of this device: no drift to show.</p>", xml_escape(model));
  }
  std::string s = fmt::format(
      "<p>{} sessions of this device with a {} result, oldest first; the red dot is the newest, the band ±1σ.</p>"
      "<table><tr><th>parameter</th><th>first</th><th>this session</th><th>change</th><th>change / 1σ</th>"
      "<th>trend</th></tr>",
      series.front().values.size(), xml_escape(model));
  for (const auto& d : series) {
    std::size_t here = d.values.size() - 1;
    for (std::size_t i = 0; i < d.sessions.size(); ++i) {
      if (d.sessions[i] == session) here = i;
    }
    const double change = d.values[here] - d.values.front();
    const double sd = d.stds[here];
    s += fmt::format(
        "<tr><td>{}</td><td class=\"num\">{:.8g}</td><td class=\"num\">{:.8g}</td><td class=\"num\">{:+.3g}</td>"
        "<td class=\"num\">{}</td><td>{}</td></tr>",
        d.name, d.values.front(), d.values[here], change, sd > 0.0 ? fmt::format("{:+.2f}", change / sd) : "—",
        svg_sparkline(d.values, d.stds));
  }
  return s + "</table>";
}

}  // namespace

std::string field_text(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return "";
  return it->is_string() ? it->get<std::string>() : it->dump();
}

std::string value_text(const json& v) {
  return v.is_number() && std::isfinite(v.get<double>()) ? fmt::format("{:.8g}", v.get<double>()) : "—";
}

std::string sigma_text(const json& v) {
  return v.is_number() && std::isfinite(v.get<double>()) ? fmt::format("{:.3g}", v.get<double>()) : "—";
}

std::string device_section(const json& outcome, const json& history, const json& export_doc) {
  const std::string serial = field_text(outcome, "serial");
  const std::string session = export_doc.value("session", "");
  const json r = outcome.value("result", json());
  std::string s =
      fmt::format("<section><h2>Device {} (serial {})</h2>", xml_escape(field_text(outcome, "id")), xml_escape(serial));
  s += verdict_block(outcome, r);
  if (r.is_object()) {
    s += fmt::format("<h3>Parameters: {} by {}, a = K·(u − b)</h3>", xml_escape(field_text(r, "model")),
                     xml_escape(field_text(r, "method")));
    s += parameter_table(r);
    s += "<h3>Poses</h3>" + pose_plots(r, export_doc, serial);
  }
  s += "<h3>Flash</h3>" + flash_block(outcome, history, session);
  s += "<h3>Drift over the device's sessions</h3>" +
       drift_block(history, r.is_object() ? field_text(r, "model") : std::string(), session);
  return s + "</section>";
}

}  // namespace calib::calibctl::report
