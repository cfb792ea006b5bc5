// SPDX-License-Identifier: MIT
// Header recognition (see csv_header.hpp): a field is lower-cased, its unit taken from brackets
// or a last `_word`, then compacted (spaces, `_`, `-`, `.` removed) and matched against the
// spellings of time, acceleration axes and temperature.
#include "csv_header.hpp"

#include <algorithm>
#include <cctype>

namespace calib::solver_io::detail {
namespace {

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t' || s.front() == '\r')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  if (s.size() >= 2 && (s.front() == '"' || s.front() == '\'') && s.back() == s.front()) {
    s.remove_prefix(1);
    s.remove_suffix(1);
  }
  return s;
}

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

std::string compact(std::string_view s) {
  std::string o;
  for (char c : s)
    if (c != ' ' && c != '_' && c != '-' && c != '.') o += c;
  return o;
}

// "time", "accel" or "" for a unit word; sets the unit.
std::string unit_kind(const std::string& u, std::string& unit) {
  const std::string c = compact(u);
  if (c == "s" || c == "sec" || c == "secs" || c == "seconds" || c == "second") return unit = "s", "time";
  if (c == "ms" || c == "msec" || c == "milliseconds") return unit = "ms", "time";
  if (c == "us" || c == "µs" || c == "usec" || c == "microseconds") return unit = "us", "time";
  if (c == "ns" || c == "nanoseconds") return unit = "ns", "time";
  if (c == "g") return unit = "g", "accel";
  if (c == "mg") return unit = "mg", "accel";
  if (c == "m/s^2" || c == "m/s2" || c == "m/s²" || c == "mps2" || c == "ms2" || c == "ms^2" || c == "ms^-2" ||
      c == "m/ss" || c == "ms-2")
    return unit = "mps2", "accel";
  if (c == "counts" || c == "count" || c == "lsb" || c == "raw" || c == "adc") return unit = "counts", "accel";
  if (c == "c" || c == "°c" || c == "degc") return unit = "c", "temp";
  return "";
}

bool is_time(const std::string& c) {
  return c == "t" || c == "time" || c == "timestamp" || c == "ts" || c == "tseconds" || c == "timeseconds" ||
         c == "elapsed" || c == "sampletime" || c == "tsec" || c == "timesec";
}

bool is_temp(const std::string& c) {
  return c == "temp" || c == "temperature" || c == "tempc" || c == "temperaturec" || c == "imutemp";
}

// 0..2 for the x/y/z acceleration axis (priority 2 = acceleration-named, 1 = bare axis), else -1.
int accel_axis(const std::string& c, int& priority) {
  static constexpr std::string_view kPrefixes[] = {"a",      "acc", "accel", "acceleration", "accelerometer",
                                                   "linacc", "accl"};
  if (c.size() == 1 && c[0] >= 'x' && c[0] <= 'z') {
    priority = 1;
    return c[0] - 'x';
  }
  const char last = c.empty() ? '\0' : c.back();
  const char first = c.empty() ? '\0' : c.front();
  if (last >= 'x' && last <= 'z') {
    const std::string_view stem(c.data(), c.size() - 1);
    for (auto p : kPrefixes)
      if (stem == p) {
        priority = 2;
        return last - 'x';
      }
  }
  if (first >= 'x' && first <= 'z') {  // xacc, x_accel
    const std::string_view rest(c.data() + 1, c.size() - 1);
    for (auto p : kPrefixes)
      if (rest == p && p != "a") {
        priority = 2;
        return first - 'x';
      }
  }
  return -1;
}

}  // namespace

void split_fields(std::string_view line, char sep, std::vector<std::string_view>& out, std::size_t max_fields) {
  out.clear();
  if (sep == ' ') {
    std::size_t i = 0;
    while (i < line.size() && out.size() < max_fields) {
      while (i < line.size() && (line[i] == ' ' || line[i] == '\t' || line[i] == '\r')) ++i;
      const std::size_t b = i;
      while (i < line.size() && line[i] != ' ' && line[i] != '\t' && line[i] != '\r') ++i;
      if (i > b) out.push_back(trim(line.substr(b, i - b)));
    }
    return;
  }
  std::size_t start = 0;
  while (out.size() < max_fields) {
    const std::size_t p = line.find(sep, start);
    out.push_back(trim(line.substr(start, p == std::string_view::npos ? std::string_view::npos : p - start)));
    if (p == std::string_view::npos) {
      while (!out.empty() && out.back().empty()) out.pop_back();  // trailing separator
      break;
    }
    start = p + 1;
  }
}

char detect_separator(std::string_view line) {
  char best = ' ';
  std::size_t most = 0;
  for (char c : {',', ';', '\t'}) {
    const auto n = static_cast<std::size_t>(std::count(line.begin(), line.end(), c));
    if (n > most) {
      most = n;
      best = c;
    }
  }
  return best;
}

HeaderMap map_header(const std::vector<std::string_view>& names) {
  HeaderMap h;
  std::array<int, 3> priority{0, 0, 0};
  for (std::size_t i = 0; i < names.size(); ++i) {
    std::string n = lower(names[i]);
    std::string unit, kind;
    // A unit in brackets: "ax (g)", "acc_x [m/s^2]", "t(ms)".
    const std::size_t open = n.find_first_of("([");
    if (open != std::string::npos) {
      const std::size_t close = n.find_first_of(")]", open);
      kind = unit_kind(n.substr(open + 1, close == std::string::npos ? std::string::npos : close - open - 1), unit);
      n = n.substr(0, open);
    }
    std::string c = compact(n);
    // A unit as the last "_word": "time_ms", "ax_g", "temp_c" (not when the rest would be empty).
    if (kind.empty()) {
      const std::size_t us = n.find_last_of("_ ");
      if (us != std::string::npos && us > 0) {
        std::string u2;
        const std::string k2 = unit_kind(n.substr(us + 1), u2);
        const std::string rest = compact(n.substr(0, us));
        int unused = 0;
        if (!k2.empty() && (is_time(rest) || is_temp(rest) || accel_axis(rest, unused) >= 0)) {
          kind = k2;
          unit = u2;
          c = rest;
        }
      }
    }
    const int col = static_cast<int>(i);
    int prio = 0;
    if (is_time(c) && h.col[kTime] < 0) {
      h.col[kTime] = col;
      if (kind == "time") h.time_unit = unit;
    } else if (is_temp(c) && h.col[kTemp] < 0) {
      h.col[kTemp] = col;
    } else if (const int axis = accel_axis(c, prio); axis >= 0 && prio > priority[static_cast<std::size_t>(axis)]) {
      priority[static_cast<std::size_t>(axis)] = prio;
      h.col[static_cast<std::size_t>(kAx + axis)] = col;
      if (kind == "accel") h.accel_unit = unit;
    }
  }
  return h;
}

}  // namespace calib::solver_io::detail
