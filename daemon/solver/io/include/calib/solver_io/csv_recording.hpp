// Reading recordings for the offline solver: CSV with a header naming its columns.
//
// Problem: recordings come from many tools; the header is the contract. Required columns
// `t_seconds` (or `t`), `ax`, `ay`, `az`; optional `gx`, `gy`, `gz` (ignored), `temp_c`.
// Failures survived: missing file, empty file, missing columns, short rows, non-numeric
// fields (an error naming the line), CRLF line ends, blank trailing lines. Non-finite
// numbers ("nan") are read as such; the static detector rejects them with the sample index.
#pragma once

#include <string>
#include <string_view>

#include "calib/result.hpp"
#include "calib/solver/static_detector.hpp"

namespace calib::solver_io {

Result<solver::Recording> parse_csv_recording(std::string_view text);
Result<solver::Recording> read_csv_recording(const std::string& path);

}  // namespace calib::solver_io
