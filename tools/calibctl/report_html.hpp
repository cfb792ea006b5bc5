// SPDX-License-Identifier: MIT
// The page of `calibctl report SESSION --html FILE`: one self-contained HTML document (inline
// CSS and SVG; no script, font, image, stylesheet or URL of any kind) built from what the
// daemon returns. Pure: the caller gathers the input; nothing here does I/O.
//
// Input (JSON):
//   export       the Export document of the session (format json)
//   histories    serial → DeviceHistory reply of each device of the session (may be missing)
//   software     {"calibctl": version, "calibd": version or null}
//   operator     {"uid": the session's owner uid, "user": its name or null}
//   generated_s  wall clock of the report, seconds since the epoch
// Numbers the solver produced are printed with 8 significant digits ({:.8g}), 1σ and bounds
// with 3, so the page text carries the result's values.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

namespace calib::calibctl::report {

std::string build_report_html(const nlohmann::json& input);

// "2026-12-20 09:41:15Z" (UTC) for seconds since the epoch.
std::string utc_time(double epoch_s);

}  // namespace calib::calibctl::report
