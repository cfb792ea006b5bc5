// CSV recording reader (see csv_recording.hpp for the format and the failures it survives).
#include "calib/solver_io/csv_recording.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fmt/format.h>
#include <cstdio>
#include <limits>
#include <memory>
#include <vector>

namespace calib::solver_io {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

std::vector<std::string_view> split(std::string_view line) {
  std::vector<std::string_view> out;
  std::size_t start = 0;
  while (true) {
    const std::size_t comma = line.find(',', start);
    out.push_back(trim(line.substr(start, comma == std::string_view::npos ? std::string_view::npos : comma - start)));
    if (comma == std::string_view::npos) break;
    start = comma + 1;
  }
  return out;
}

bool parse_double(std::string_view s, double& v) {
  if (s.empty()) return false;
  if (s == "nan" || s == "NaN" || s == "NAN") {
    v = std::numeric_limits<double>::quiet_NaN();
    return true;
  }
  if (s.front() == '+') s.remove_prefix(1);
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  return ec == std::errc() && ptr == s.data() + s.size();
}

}  // namespace

Result<solver::Recording> parse_csv_recording(std::string_view text) {
  std::size_t pos = 0;
  std::size_t line_no = 0;
  auto next_line = [&](std::string_view& line) {
    while (pos < text.size()) {
      const std::size_t nl = text.find('\n', pos);
      line = text.substr(pos, nl == std::string_view::npos ? std::string_view::npos : nl - pos);
      pos = nl == std::string_view::npos ? text.size() : nl + 1;
      ++line_no;
      if (!trim(line).empty()) return true;
    }
    return false;
  };
  std::string_view header;
  if (!next_line(header)) return fail(ErrorCode::kInsufficientData, "the file is empty");
  const auto names = split(header);
  constexpr int kT = 0, kAx = 1, kAy = 2, kAz = 3, kTemp = 4;
  std::array<int, 5> col{-1, -1, -1, -1, -1};
  for (std::size_t i = 0; i < names.size(); ++i) {
    const std::string_view n = names[i];
    const int c = static_cast<int>(i);
    if (n == "t_seconds" || n == "t") col[kT] = c;
    else if (n == "ax") col[kAx] = c;
    else if (n == "ay") col[kAy] = c;
    else if (n == "az") col[kAz] = c;
    else if (n == "temp_c") col[kTemp] = c;
  }
  for (int k : {kT, kAx, kAy, kAz})
    if (col[static_cast<std::size_t>(k)] < 0)
      return fail(ErrorCode::kInvalidArgument,
                  "the header must name t_seconds (or t), ax, ay and az; got: " + std::string(trim(header)));
  solver::Recording rec;
  const auto rows = static_cast<std::size_t>(std::count(text.begin() + static_cast<long>(pos), text.end(), '\n') + 1);
  rec.t_s.reserve(rows);
  rec.accel.reserve(rows);
  if (col[kTemp] >= 0) rec.temp_c.reserve(rows);
  std::string_view line;
  while (next_line(line)) {
    const auto f = split(line);
    if (f.size() < names.size())
      return fail(ErrorCode::kInvalidArgument, fmt::format("line {}: {} fields, header has {}", line_no, f.size(), names.size()));
    std::array<double, 5> v{};
    for (int k = 0; k < 5; ++k) {
      const int c = col[static_cast<std::size_t>(k)];
      if (c < 0) continue;
      if (!parse_double(f[static_cast<std::size_t>(c)], v[static_cast<std::size_t>(k)]))
        return fail(ErrorCode::kInvalidArgument,
                    fmt::format("line {}: '{}' is not a number", line_no, f[static_cast<std::size_t>(c)]));
    }
    rec.t_s.push_back(v[kT]);
    rec.accel.emplace_back(v[kAx], v[kAy], v[kAz]);
    if (col[kTemp] >= 0) rec.temp_c.push_back(v[kTemp]);
  }
  if (rec.accel.empty()) return fail(ErrorCode::kInsufficientData, "the file has a header but no samples");
  return rec;
}

Result<solver::Recording> read_csv_recording(const std::string& path) {
  std::unique_ptr<std::FILE, int (*)(std::FILE*)> f(std::fopen(path.c_str(), "rb"), std::fclose);
  if (!f) return fail(ErrorCode::kNotFound, fmt::format("cannot open '{}': {}", path, std::strerror(errno)));
  std::string text;
  if (std::fseek(f.get(), 0, SEEK_END) == 0) {
    const long size = std::ftell(f.get());
    if (size > 0) text.reserve(static_cast<std::size_t>(size));
    std::rewind(f.get());
  }
  char buf[1 << 16];
  while (std::size_t n = std::fread(buf, 1, sizeof buf, f.get())) text.append(buf, n);
  if (std::ferror(f.get())) return fail(ErrorCode::kIo, fmt::format("reading '{}' failed", path));
  return parse_csv_recording(text);
}

}  // namespace calib::solver_io
