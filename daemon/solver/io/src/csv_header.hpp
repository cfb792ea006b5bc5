// SPDX-License-Identifier: MIT
// Header recognition for the CSV reader: which column is time, ax, ay, az or temperature, and
// the unit a header field states (`ax (g)`, `t_ms`, `acc_x [m/s^2]`). See csv_recording.hpp.
#pragma once

#include <array>
#include <string>
#include <string_view>
#include <vector>

namespace calib::solver_io::detail {

enum Column { kTime = 0, kAx = 1, kAy = 2, kAz = 3, kTemp = 4, kColumns = 5 };

struct HeaderMap {
  std::array<int, kColumns> col{-1, -1, -1, -1, -1};
  std::string time_unit;   // "", "s", "ms", "us", "ns"
  std::string accel_unit;  // "", "g", "mg", "mps2", "counts"
  bool has_accel() const { return col[kAx] >= 0 && col[kAy] >= 0 && col[kAz] >= 0; }
};

// Fields of one line split at `sep` (' ' = runs of spaces/tabs), trimmed and unquoted; at most
// `max_fields` of them (the data rows need only the columns they use: the rest is not split).
void split_fields(std::string_view line, char sep, std::vector<std::string_view>& out,
                  std::size_t max_fields = static_cast<std::size_t>(-1));
// The separator that splits `line` into the most fields (',', ';', '\t', else ' ').
char detect_separator(std::string_view line);
HeaderMap map_header(const std::vector<std::string_view>& names);

}  // namespace calib::solver_io::detail
