// SPDX-License-Identifier: MIT
// Human-mode rendering for calibctl (see ui_render.hpp).
#include "ui_render.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <string_view>

#include "calib/utf8.hpp"

namespace calib::calibctl {
namespace {

constexpr std::array<const char*, 3> kAxis{"X", "Y", "Z"};
// A component smaller than this (|cos|) is not mentioned as a lean direction.
constexpr double kLeanThreshold = 0.2;

std::string signed_axis(int axis, double v) {
  return std::string(v >= 0 ? "+" : "-") + kAxis[static_cast<std::size_t>(axis)];
}

std::string pad_center(const std::string& text, int width) {
  // Width in code points (the texts here are single-width characters).
  int len = 0;
  for (unsigned char c : text) len += (c & 0xC0) != 0x80;
  const int left = std::max(0, (width - len) / 2);
  const int right = std::max(0, width - len - left);
  return std::string(static_cast<std::size_t>(left), ' ') + text + std::string(static_cast<std::size_t>(right), ' ');
}

double json_num(const nlohmann::json& j, double fallback = std::nan("")) {
  return j.is_number() ? j.get<double>() : fallback;
}

}  // namespace

std::string terminal_safe(std::string_view text) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size();) {
    char32_t cp = 0;
    const std::size_t n = utf8::sequence_at(text, i, cp);
    if (n == 0) {
      out += fmt::format("\\x{:02X}", static_cast<unsigned char>(text[i]));
      ++i;
      continue;
    }
    if (utf8::terminal_inert(cp)) {
      out.append(text.substr(i, n));
    } else if (cp < 0x80) {
      out += fmt::format("\\x{:02X}", static_cast<unsigned>(cp));
    } else {
      out += fmt::format("\\u{{{:04X}}}", static_cast<unsigned>(cp));
    }
    i += n;
  }
  return out;
}

std::string render_pose_picture(const Vec3& g, std::string_view label, int pose_index, int pose_count) {
  const double norm = std::sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  Vec3 u = norm > 0 ? Vec3{g[0] / norm, g[1] / norm, g[2] / norm} : Vec3{0, 0, 1};
  int major = 0;
  for (int i = 1; i < 3; ++i) {
    if (std::fabs(u[static_cast<std::size_t>(i)]) > std::fabs(u[static_cast<std::size_t>(major)])) major = i;
  }
  std::string lean;
  for (int i = 0; i < 3; ++i) {
    const double v = u[static_cast<std::size_t>(i)];
    if (i == major || std::fabs(v) < kLeanThreshold) continue;
    if (!lean.empty()) lean += " and ";
    lean += signed_axis(i, v);
  }
  const std::string face = signed_axis(major, u[static_cast<std::size_t>(major)]) + " face up";
  const double tilt_deg = std::acos(std::clamp(std::fabs(u[static_cast<std::size_t>(major)]), 0.0, 1.0)) * 180.0 / M_PI;
  constexpr int kInner = 21;
  std::string out;
  out += fmt::format("  Pose {} of {}: {}\n", pose_index + 1, pose_count, terminal_safe(label));
  out += "             ▲  UP\n";
  out += "             │\n";
  out += "  ╭──────────┴──────────╮\n";
  out += "  │" + pad_center(face, kInner) + "│\n";
  out += "  │" + pad_center(lean.empty() ? std::string("level") : "tilted toward " + lean, kInner) + "│\n";
  out += "  ╰─────────────────────╯\n";
  out += fmt::format("  up in device frame: [{:+.3f} {:+.3f} {:+.3f}]", u[0], u[1], u[2]);
  if (!lean.empty())
    out += fmt::format(", {:.0f}° from {}", tilt_deg, signed_axis(major, u[static_cast<std::size_t>(major)]));
  out += "\n";
  return out;
}

std::string render_bar(double fraction, int width) {
  if (!std::isfinite(fraction)) fraction = 0.0;
  fraction = std::clamp(fraction, 0.0, 1.0);
  const int full = static_cast<int>(std::lround(fraction * width));
  std::string bar = "[";
  for (int i = 0; i < width; ++i) bar += i < full ? "█" : "░";
  bar += fmt::format("] {:3.0f}%", fraction * 100.0);
  return bar;
}

std::string render_progress_line(double stillness, double progress, int width) {
  return "still " + render_bar(stillness, width) + "  collect " + render_bar(progress, width);
}

std::string render_outcome(const nlohmann::json& outcome) {
  std::string out;
  out += fmt::format("Device {} (serial {})\n", terminal_safe(outcome.value("id", "?")),
                     terminal_safe(outcome.value("serial", "?")));
  const auto& r = outcome.contains("result") ? outcome["result"] : nlohmann::json();
  if (r.is_object()) {
    out += fmt::format("  model {}  method {}\n", r.value("model", "?"), r.value("method", "?"));
    const auto& k = r.value("matrix", nlohmann::json::array());
    const auto& ks = r.value("matrix_std", nlohmann::json::array());
    out += "  K (m/s² per input unit) ± 1σ:\n";
    for (std::size_t i = 0; i < 3 && i < k.size(); ++i) {
      out += "   ";
      for (std::size_t j = 0; j < 3 && j < k[i].size(); ++j) {
        const double s = (i < ks.size() && j < ks[i].size()) ? json_num(ks[i][j]) : std::nan("");
        out += fmt::format(" {:+.6e} ± {:.1e}", json_num(k[i][j]), s);
      }
      out += "\n";
    }
    const auto& b = r.value("bias", nlohmann::json::array());
    const auto& bs = r.value("bias_std", nlohmann::json::array());
    out += "  b (input units) ± 1σ:\n   ";
    for (std::size_t i = 0; i < 3 && i < b.size(); ++i) {
      out += fmt::format(" {:+.5g} ± {:.2g}", json_num(b[i]), i < bs.size() ? json_num(bs[i]) : std::nan(""));
    }
    out += "\n";
    if (r.contains("rms_norm_error_before") || r.contains("rms_norm_error_after")) {
      out += fmt::format("  RMS(‖a‖ − g): {:.5f} → {:.5f} m/s²\n",
                         json_num(r.value("rms_norm_error_before", nlohmann::json())),
                         json_num(r.value("rms_norm_error_after", nlohmann::json())));
    }
    const bool accepted = r.value("accepted", false);
    out += std::string("  verdict: ") + (accepted ? "ACCEPTED" : "REJECTED") + "\n";
    for (const auto& reason : r.value("reasons", nlohmann::json::array())) {
      if (reason.is_object()) {
        out += fmt::format("    - {}: {}\n", terminal_safe(reason.value("code", "?")),
                           terminal_safe(reason.value("detail", "")));
      } else if (reason.is_string()) {
        out += "    - " + terminal_safe(reason.get<std::string>()) + "\n";
      }
    }
  } else {
    out += "  no result\n";
  }
  const auto& gen = outcome.contains("generation") ? outcome["generation"] : nlohmann::json();
  out += fmt::format("  written: {}  verified: {}  generation: {}\n", outcome.value("written", false) ? "yes" : "no",
                     outcome.value("verified", false) ? "yes" : "no", gen.is_number() ? gen.dump() : std::string("-"));
  if (outcome.contains("error") && outcome["error"].is_string()) {
    out += "  ERROR: " + terminal_safe(outcome["error"].get<std::string>()) + "\n";
  }
  return out;
}

}  // namespace calib::calibctl
