// SPDX-License-Identifier: MIT
// The human form of `calibctl history` (see history_text.hpp).
#include "history_text.hpp"

#include <fmt/format.h>

#include "report_html.hpp"
#include "ui_render.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

std::string text_of(const json& j, const char* key, const char* none = "-") {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return none;
  return terminal_safe(it->is_string() ? it->get<std::string>() : it->dump());
}

// The device's verdict in one session: accepted / rejected, or what stopped it.
std::string verdict(const json& outcome) {
  if (!outcome.is_object()) return "-";
  const json r = outcome.value("result", json());
  if (r.is_object()) return r.value("accepted", false) ? "accepted" : "rejected";
  return outcome.value("error", json()).is_string() ? "error" : "-";
}

}  // namespace

std::string format_history(const json& h) {
  const json sessions = h.value("sessions", json::array());
  const json writes = h.value("flash_writes", json::array());
  std::string s = fmt::format("device {} (serial {}): {} session(s), {} flash write(s)\n", text_of(h, "device"),
                              text_of(h, "serial"), sessions.size(), writes.size());
  s += fmt::format("{:<22} {:<10} {:<21} {:<5} {:<6} {:<13} {:<9} {:>4} {:>5}  {}\n", "SESSION", "STATE", "CREATED",
                   "PLAN", "MODEL", "METHOD", "VERDICT", "GEN", "OWNER", "RMS AFTER m/s²");
  for (const auto& e : sessions) {
    const json outcome = e.value("outcome", json());
    const json r = outcome.is_object() ? outcome.value("result", json()) : json();
    const json rms = r.is_object() ? r.value("rms_norm_error_after", json()) : json();
    s += fmt::format("{:<22} {:<10} {:<21} {:<5} {:<6} {:<13} {:<9} {:>4} {:>5}  {}\n", text_of(e, "session"),
                     text_of(e, "state"), report::utc_time(e.value("created_s", 0.0)), text_of(e, "plan"),
                     text_of(e, "model"), text_of(e, "method"), verdict(outcome),
                     outcome.is_object() ? text_of(outcome, "generation") : "-", text_of(e, "owner_uid"),
                     rms.is_number() ? fmt::format("{:.3e}", rms.get<double>()) : "-");
  }
  s += fmt::format("flash writes:\n{:<21} {:<22} {:>6} {:>6} {:>6}  {}\n", "TIME", "SESSION", "UID", "BEFORE", "AFTER",
                   "ERROR");
  for (const auto& w : writes) {
    s += fmt::format("{:<21} {:<22} {:>6} {:>6} {:>6}  {}\n", report::utc_time(w.value("time_s", 0.0)),
                     text_of(w, "session", "(direct)"), text_of(w, "uid"), text_of(w, "old_generation", "none"),
                     text_of(w, "new_generation", "none"), text_of(w, "error", ""));
  }
  if (writes.empty()) s += "(none)\n";
  return s;
}

}  // namespace calib::calibctl
