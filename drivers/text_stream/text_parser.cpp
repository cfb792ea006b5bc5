// Pure parser for the text-stream family. Problem: hobby and lab IMUs print samples as text
// in every dialect — commas, tabs, runs of spaces, semicolons, CRLF, headers and comments,
// a torn first line when the port is opened mid-stream. Survives all of those by treating
// any run of separators as one, ignoring blank and '#' lines and rejecting (never guessing
// at) lines that are not exactly 3 or 4 finite numbers, or whose values overflow int32
// fixed point.
#include <charconv>
#include <cmath>
#include <vector>

#include "calib/drivers/text_stream.hpp"

namespace calib::drivers {
namespace {

bool is_separator(char c) { return c == ',' || c == ';' || c == ' ' || c == '\t'; }

}  // namespace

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
    case TextUnits::kCounts: scale = 1.0; break;
    case TextUnits::kG: scale = kTextFixedCountsPerG; break;
    case TextUnits::kMps2: scale = kTextFixedCountsPerG / kStandardGravityMps2; break;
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
    case TextTimeUnits::kSeconds: us *= 1e6; break;
    case TextTimeUnits::kMillis: us *= 1e3; break;
    case TextTimeUnits::kMicros: break;
  }
  if (us > 1.8e19) return std::nullopt;
  return static_cast<std::uint64_t>(std::llround(us));
}

}  // namespace calib::drivers
