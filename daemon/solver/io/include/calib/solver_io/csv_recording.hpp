// SPDX-License-Identifier: MIT
// Reading recordings for the offline solver: delimited text with or without a header.
//
// Problem: recordings come from many loggers and every logger spells its file differently.
// The reader finds, without being told:
//  * the separator: `,` `;` tab, or runs of spaces (the one that splits the header, or the first
//    data line, into the most fields);
//  * a UTF-8 byte-order mark, CRLF or CR line ends, blank lines anywhere, quoted fields;
//  * metadata lines before the header (`Fs,100`, `Logging Type,0`: a `Fs`/`rate`/`sample_rate`
//    line gives the sample rate);
//  * the header, case-insensitively: time `t`, `time`, `timestamp`, `t_seconds`, `time_ms`,
//    `t (us)`…; acceleration `ax`, `x`, `accX`, `AccX`, `acc_x`, `accel_x`, `acceleration_x`,
//    `ax (g)`, `acc_x [m/s^2]`… (acceleration-named columns win over bare `x`); temperature
//    `temp`, `temp_c`, `temperature`; every other column is ignored. A unit in brackets or as a
//    last `_word` is read: time s/ms/us/ns, acceleration g/mg/m/s²/counts (mg is converted to g);
//  * no header at all: 3 or 6 numeric columns are ax ay az [gx gy gz] without time, 4 or 7 are
//    t ax ay az [gx gy gz]; other counts need a header.
// Time: seconds from the header unit, else inferred from the median spacing (the unit that puts
// the rate between 2 Hz and 20 kHz) and reported as inferred; no time column needs a rate
// (CsvOptions::rate_hz, or the metadata rate). Equal successive time stamps are kept (bursty
// host time stamps); decreasing ones are an error.
// Failures: missing/empty file, no acceleration columns, short rows, non-numeric fields — each
// an error naming the line, the column number and the column's name. "nan" reads as NaN (the
// static detector rejects it with its sample index).
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/static_detector.hpp"

namespace calib::solver_io {

struct CsvOptions {
  double rate_hz = 0.0;  // > 0: sample times are row / rate_hz (required without a time column)
};

struct CsvInfo {
  char separator = ',';  // ',', ';', '\t' or ' ' (runs of whitespace)
  bool has_header = true;
  int header_line = 0;               // 1-based line of the header (0: none)
  int metadata_lines = 0;            // lines before the header that were skipped
  std::vector<std::string> columns;  // header fields as written (or generated names)
  bool has_time = true;              // false: times are row / rate
  std::string time_unit = "s";       // unit of the time column: s, ms, us, ns
  std::string time_unit_source;      // "header", "inferred" or "rate" (no time column)
  double rate_hz = 0.0;              // rate used without a time column (option or metadata)
  std::string accel_unit;            // from the header: "g", "mps2", "counts" ("" = not stated)
  bool accel_from_mg = false;        // the header said mg; values were divided by 1000 (now g)
};

struct CsvRead {
  solver::Recording rec;  // t_s in seconds
  CsvInfo info;
};

Result<CsvRead> parse_csv(std::string_view text, const CsvOptions& opt = {});
Result<CsvRead> read_csv(const std::string& path, const CsvOptions& opt = {});

// The recording only (same rules, default options).
Result<solver::Recording> parse_csv_recording(std::string_view text);
Result<solver::Recording> read_csv_recording(const std::string& path);

}  // namespace calib::solver_io
