// SPDX-License-Identifier: MIT
// libFuzzer target: the offline solver's CSV reader (separator, header, unit and time-unit
// detection). The first byte chooses whether a rate is given. An accepted recording has one
// time stamp per sample, in non-decreasing order.
#include <cstdlib>
#include <string_view>

#include "calib/solver_io/csv_recording.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  calib::solver_io::CsvOptions opt;
  opt.rate_hz = (data[0] & 1U) != 0 ? 100.0 : 0.0;
  const std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  auto r = calib::solver_io::parse_csv(text, opt);
  if (!r) return 0;
  const auto& rec = r->rec;
  if (rec.t_s.size() != rec.accel.size()) std::abort();
  if (!rec.temp_c.empty() && rec.temp_c.size() != rec.accel.size()) std::abort();
  for (std::size_t i = 1; i < rec.t_s.size(); ++i) {
    if (rec.t_s[i] < rec.t_s[i - 1]) std::abort();
  }
  return 0;
}
