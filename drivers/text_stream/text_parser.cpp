// SPDX-License-Identifier: MIT
// Pure parser for the text-stream family. Problem: hobby and lab IMUs print samples as text
// in every dialect — commas, tabs, runs of spaces, semicolons, CRLF, headers and comments,
// a torn first line when the port is opened mid-stream. Survives all of those by treating
// any run of separators as one, ignoring blank and '#' lines and rejecting (never guessing
// at) lines that are not exactly 3 or 4 finite numbers, or whose values overflow int32
// fixed point. recognise_text_line() adds the hobby layouts (six-axis columns, i2cdevlib's
// "a/g:" lines, "ax:296 ay:-442" labels), names the one it recognised, and treats a line of
// labels only as a header; text_units_hint() says when magnitudes contradict the units.
#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <vector>

#include "calib/drivers/text_stream.hpp"

namespace calib::drivers {
namespace {

bool is_separator(char c) {
  return c == ',' || c == ';' || c == ' ' || c == '\t';
}

std::string_view trim(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n' || is_separator(line.back()))) {
    line.remove_suffix(1);
  }
  while (!line.empty() && is_separator(line.front())) line.remove_prefix(1);
  return line;
}

std::vector<std::string_view> tokens(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_separator(line[i])) ++i;
    const std::size_t start = i;
    while (i < line.size() && !is_separator(line[i])) ++i;
    if (i > start) out.push_back(line.substr(start, i - start));
  }
  return out;
}

std::optional<double> number(std::string_view t) {
  if (!t.empty() && t.front() == '+') t.remove_prefix(1);
  double v = 0.0;
  auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
  if (t.empty() || ec != std::errc() || ptr != t.data() + t.size() || !std::isfinite(v)) return std::nullopt;
  return v;
}

std::string lower(std::string_view t) {
  std::string s(t);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return s;
}

bool is_label(std::string_view t) {
  return !t.empty() && std::all_of(t.begin(), t.end(), [](unsigned char c) { return std::isalpha(c) || c == '_'; });
}

Result<RecognisedLine> from_numbers(const std::vector<double>& v, TextLayout six, TextLayout xyz3) {
  RecognisedLine r;
  std::size_t a = 0;
  if (v.size() == 4 || v.size() == 7) {
    r.line.t = v[0];
    a = 1;
  }
  if (v.size() == 3 || v.size() == 4) {
    r.layout = v.size() == 3 ? xyz3 : TextLayout::kTimeXyz;
  } else if (v.size() == 6 || v.size() == 7) {
    r.layout = v.size() == 6 ? six : TextLayout::kTimeSixAxis;
    r.gyro = std::array<double, 3>{v[a + 3], v[a + 4], v[a + 5]};
  } else {
    return fail(ErrorCode::kProtocol, "expected 3, 4, 6 or 7 numbers, got " + std::to_string(v.size()));
  }
  r.line.accel = {v[a], v[a + 1], v[a + 2]};
  return r;
}

// "ax:296 ay:-442 az:17344" and "ax: 296, ay = -442": label, ':' or '=', number.
Result<RecognisedLine> labelled(const std::vector<std::string_view>& toks) {
  std::array<std::optional<double>, 6> v{};  // ax ay az gx gy gz
  std::optional<double> t;
  static constexpr std::array<std::string_view, 6> kNames{"ax", "ay", "az", "gx", "gy", "gz"};
  for (std::size_t i = 0; i < toks.size(); ++i) {
    std::string_view tok = toks[i];
    const auto sep = tok.find_first_of(":=");
    if (sep == std::string_view::npos) return fail(ErrorCode::kProtocol, "unlabelled field in a labelled line");
    const std::string label = lower(tok.substr(0, sep));
    std::string_view value = tok.substr(sep + 1);
    if (value.empty()) {
      if (i + 1 >= toks.size()) return fail(ErrorCode::kProtocol, "label " + label + " without a value");
      value = toks[++i];
    }
    const auto x = number(value);
    if (!x) return fail(ErrorCode::kProtocol, "value of " + label + " is not a number");
    const auto it = std::find(kNames.begin(), kNames.end(), label);
    if (it != kNames.end()) {
      v[static_cast<std::size_t>(it - kNames.begin())] = x;
    } else if (label == "t" || label == "time" || label == "ts" || label == "timestamp") {
      t = x;
    }
  }
  if (!v[0] || !v[1] || !v[2]) return fail(ErrorCode::kProtocol, "labelled line without ax, ay and az");
  RecognisedLine r;
  r.layout = TextLayout::kLabelled;
  r.line.t = t;
  r.line.accel = {*v[0], *v[1], *v[2]};
  if (v[3] && v[4] && v[5]) r.gyro = std::array<double, 3>{*v[3], *v[4], *v[5]};
  return r;
}

}  // namespace

std::string_view text_layout_name(TextLayout layout) noexcept {
  switch (layout) {
    case TextLayout::kXyz:
      return "ax,ay,az";
    case TextLayout::kTimeXyz:
      return "t,ax,ay,az";
    case TextLayout::kSixAxis:
      return "ax,ay,az,gx,gy,gz";
    case TextLayout::kTimeSixAxis:
      return "t,ax,ay,az,gx,gy,gz";
    case TextLayout::kI2cdevlibAg:
      return "i2cdevlib a/g";
    case TextLayout::kLabelled:
      return "labelled ax:/ay:/az:";
  }
  return "unknown";
}

Result<RecognisedLine> recognise_text_line(std::string_view line) {
  line = trim(line);
  if (line.empty() || line.front() == '#') return fail(ErrorCode::kNotFound, "blank or comment line");
  const bool ag = line.starts_with("a/g:");
  if (ag) line.remove_prefix(4);
  const auto toks = tokens(line);
  if (!ag && std::all_of(toks.begin(), toks.end(), is_label)) return fail(ErrorCode::kNotFound, "header line");
  if (!ag && line.find_first_of(":=") != std::string_view::npos) return labelled(toks);
  std::vector<double> v;
  for (std::size_t i = 0; i < toks.size(); ++i) {
    const auto x = number(toks[i]);
    if (!x) return fail(ErrorCode::kProtocol, "field " + std::to_string(i + 1) + " is not a number");
    v.push_back(*x);
  }
  if (ag) {
    if (v.size() != 6) return fail(ErrorCode::kProtocol, "a/g line without 6 numbers");
    return from_numbers(v, TextLayout::kI2cdevlibAg, TextLayout::kXyz);
  }
  return from_numbers(v, TextLayout::kSixAxis, TextLayout::kXyz);
}

std::optional<std::string> text_units_hint(const std::array<double, 3>& a, const TextFormat& format) {
  const double m = std::sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2]);
  char buf[200];
  auto counts_hint = [&]() -> std::string {
    double best = 256.0;
    for (double c = 256.0; c <= 65536.0; c *= 2.0) {
      if (std::abs(std::log(m / c)) < std::abs(std::log(m / best))) best = c;
    }
    std::snprintf(buf, sizeof buf,
                  "|a| = %.0f looks like raw counts (nearest usual sensitivity %.0f counts/g, e.g. MPU6050 at "
                  "±2 g is 16384): set units=counts counts_per_g=%.0f",
                  m, best, best);
    return buf;
  };
  switch (format.units) {
    case TextUnits::kG:
      if (m > 30.0) return counts_hint();
      if (m > 6.0 && m < 14.0) {
        std::snprintf(buf, sizeof buf, "|a| = %.2f looks like m/s², not g: set units=mps2", m);
        return std::string(buf);
      }
      return std::nullopt;
    case TextUnits::kMps2:
      if (m > 300.0) return counts_hint();
      if (m > 0.6 && m < 1.4) {
        std::snprintf(buf, sizeof buf, "|a| = %.3f looks like g, not m/s²: set units=g", m);
        return std::string(buf);
      }
      return std::nullopt;
    case TextUnits::kCounts:
      if (format.counts_per_g > 0.0 && m > 30.0 && (m / format.counts_per_g > 2.0 || m / format.counts_per_g < 0.5)) {
        return counts_hint() + " (configured " + std::to_string(static_cast<long>(format.counts_per_g)) + ")";
      }
      if (m <= 30.0 && m > 0.0) {
        std::snprintf(buf, sizeof buf, "|a| = %.3f is too small for counts: set units=g or units=mps2", m);
        return std::string(buf);
      }
      return std::nullopt;
  }
  return std::nullopt;
}

Result<TextLine> parse_text_line(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == '\n' || is_separator(line.back()))) {
    line.remove_suffix(1);
  }
  while (!line.empty() && is_separator(line.front())) line.remove_prefix(1);
  if (line.empty() || line.front() == '#') return fail(ErrorCode::kNotFound, "blank or comment line");

  std::array<double, 4> values{};
  std::size_t count = 0;
  std::size_t i = 0;
  while (i < line.size()) {
    while (i < line.size() && is_separator(line[i])) ++i;
    if (i >= line.size()) break;
    if (count == values.size()) return fail(ErrorCode::kProtocol, "more than 4 fields");
    const char* begin = line.data() + i;
    const char* end = line.data() + line.size();
    if (*begin == '+') ++begin;  // from_chars rejects a leading '+'
    double v = 0.0;
    auto [ptr, ec] = std::from_chars(begin, end, v);
    if (ec != std::errc() || (ptr != end && !is_separator(*ptr)) || !std::isfinite(v)) {
      return fail(ErrorCode::kProtocol, "field " + std::to_string(count + 1) + " is not a number");
    }
    values[count++] = v;
    i = static_cast<std::size_t>(ptr - line.data());
  }
  TextLine out;
  if (count == 3) {
    out.accel = {values[0], values[1], values[2]};
  } else if (count == 4) {
    out.t = values[0];
    out.accel = {values[1], values[2], values[3]};
  } else {
    return fail(ErrorCode::kProtocol, "expected 3 or 4 fields, got " + std::to_string(count));
  }
  return out;
}

double text_counts_per_g(const TextFormat& format) {
  return format.units == TextUnits::kCounts ? format.counts_per_g : kTextFixedCountsPerG;
}

Result<std::array<std::int32_t, 3>> text_accel_to_fixed(const TextLine& line, const TextFormat& format) {
  double scale = 1.0;
  switch (format.units) {
    case TextUnits::kCounts:
      scale = 1.0;
      break;
    case TextUnits::kG:
      scale = kTextFixedCountsPerG;
      break;
    case TextUnits::kMps2:
      scale = kTextFixedCountsPerG / kStandardGravityMps2;
      break;
  }
  std::array<std::int32_t, 3> out{};
  for (std::size_t k = 0; k < 3; ++k) {
    const double v = std::round(line.accel[k] * scale);
    if (!(v >= -2147483648.0 && v <= 2147483647.0)) {
      return fail(ErrorCode::kProtocol, "accel value out of fixed-point range");
    }
    out[k] = static_cast<std::int32_t>(v);
  }
  return out;
}

std::optional<std::uint64_t> text_time_to_us(const TextLine& line, const TextFormat& format) {
  if (!line.t || *line.t < 0.0) return std::nullopt;
  double us = *line.t;
  switch (format.time_units) {
    case TextTimeUnits::kSeconds:
      us *= 1e6;
      break;
    case TextTimeUnits::kMillis:
      us *= 1e3;
      break;
    case TextTimeUnits::kMicros:
      break;
  }
  if (us > 1.8e19) return std::nullopt;
  return static_cast<std::uint64_t>(std::llround(us));
}

}  // namespace calib::drivers
