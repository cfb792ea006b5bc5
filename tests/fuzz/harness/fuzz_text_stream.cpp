// SPDX-License-Identifier: MIT
// libFuzzer target: the text-stream line parser (parse_text_line, recognise_text_line) and
// the unit conversions behind it, one line per LF. The first byte picks the configured units
// and time unit, so the fixed-point conversion sees every format.
#include <cstdlib>
#include <string_view>

#include "calib/drivers/text_stream.hpp"

namespace drv = calib::drivers;

namespace {

void on_line(std::string_view line, const drv::TextFormat& format) {
  if (auto p = drv::parse_text_line(line)) {
    (void)drv::text_accel_to_fixed(*p, format);
    (void)drv::text_time_to_us(*p, format);
    (void)drv::text_units_hint(p->accel, format);
  }
  if (auto r = drv::recognise_text_line(line)) {
    (void)drv::text_layout_name(r->layout);
    (void)drv::text_accel_to_fixed(r->line, format);
    (void)drv::text_time_to_us(r->line, format);
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  drv::TextFormat format;
  format.units = static_cast<drv::TextUnits>(data[0] % 3);
  format.time_units = static_cast<drv::TextTimeUnits>((data[0] / 3) % 3);
  constexpr double kCountsPerG[] = {0.0, 1.0, 16384.0, 1e-30};
  format.counts_per_g = kCountsPerG[(data[0] / 9) % 4];
  std::string_view text(reinterpret_cast<const char*>(data + 1), size - 1);
  while (!text.empty()) {
    const std::size_t nl = text.find('\n');
    on_line(text.substr(0, nl), format);
    if (nl == std::string_view::npos) break;
    text.remove_prefix(nl + 1);
  }
  (void)drv::text_counts_per_g(format);
  return 0;
}
