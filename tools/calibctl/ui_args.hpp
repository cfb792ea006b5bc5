// SPDX-License-Identifier: MIT
// Argument interpretation for calibctl's daemon commands, kept pure so it is testable:
// --plan (a standard plan name or a FILE of poses), --rig unix:PATH, and the write
// confirmation rule (--yes, or an interactive "y" on a tty; never without a tty).
#pragma once

#include <functional>
#include <nlohmann/json.hpp>
#include <string>

#include "calib/result.hpp"

namespace calib::calibctl {

// "6" | "12" | "18" | "26" → {"plan": "<n>"}; anything else is a file:
//   JSON: [{"gravity":[x,y,z],"label":"..."}, ...] or {"poses":[...]} (label optional),
//   or text: one pose per line "x y z [label...]" (# comments).
// → {"plan": "custom", "poses": [...]} with gravity normalised to unit length.
Result<nlohmann::json> parse_plan_argument(const std::string& arg);
// Same, from already-read file content (the part of the above that does no I/O).
Result<nlohmann::json> parse_plan_text(const std::string& content);

// "unix:/path/to/rig.sock" → "/path/to/rig.sock".
Result<std::string> parse_rig_spec(const std::string& spec);

// The write-confirmation rule. `ask` is called only when interactive and returns the
// line typed by the operator.
enum class WriteConsent { kGranted, kDeclined, kNoTty };
WriteConsent confirm_write(bool yes_flag, bool stdin_is_tty, const std::string& question,
                           const std::function<std::string(const std::string&)>& ask);

}  // namespace calib::calibctl
