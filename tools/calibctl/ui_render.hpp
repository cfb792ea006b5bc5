// SPDX-License-Identifier: MIT
// Text rendering for calibctl's human mode: the pose picture (a Unicode drawing of the
// device with the up arrow for the requested gravity direction), the stillness /
// collection progress bar, and the final table of parameters ± 1σ with the verdict.
// Pure functions of their inputs (testable, no I/O). Plus terminal_safe(), which every human
// output path applies to text that came from a device or the daemon.
#pragma once

#include <array>
#include <nlohmann/json.hpp>
#include <string>
#include <string_view>

namespace calib::calibctl {

using Vec3 = std::array<double, 3>;

// `text` with everything a terminal would act on made visible: C0 controls (ESC, BEL, CR, LF,
// TAB...), DEL, C1 controls, Unicode line separators and bidirectional overrides become
// \xNN or \u{NNNN}; invalid UTF-8 bytes become \xNN. Printable UTF-8 passes unchanged.
std::string terminal_safe(std::string_view text);

// Gravity "up" direction in the device frame → multi-line picture: the device face that
// must point up, the edges/corners it leans toward, and an up arrow. `label` is printed
// under it ("+Z up", "X down, tilted 45° about Y").
std::string render_pose_picture(const Vec3& gravity_up, std::string_view label, int pose_index, int pose_count);

// "[██████░░░░]  60%": fraction clamped to [0, 1]; width in cells.
std::string render_bar(double fraction, int width);

// One status line for a prompt: stillness and collection bars.
std::string render_progress_line(double stillness, double progress, int width);

// The per-device result table: K and b with ± 1σ (from a solve-shaped JSON result),
// RMS before/after, verdict with reasons; then written / verified / generation / error.
std::string render_outcome(const nlohmann::json& outcome);

}  // namespace calib::calibctl
