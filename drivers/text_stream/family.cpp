// SPDX-License-Identifier: MIT
// The text-stream family descriptor: options, probe and open (see calib/drivers/family.hpp).
// Probe: listening only (nothing is written): the port is a text stream when at least two
// complete lines after the first newline (the first may be torn) are sample lines of a
// layout recognise_text_line() knows (3/4 columns, six-axis, i2cdevlib a/g, labelled).
// Listed last: any more specific family that matches the same bytes wins.
#include "calib/drivers/family.hpp"

#include <array>
#include <string_view>

#include "calib/drivers/text_stream.hpp"

namespace calib::drivers::text_stream {
namespace {

constexpr std::array<OptionSpec, 6> kOptions = {{
    {"serial", OptionType::kString, "", "serial number (the stream carries none; discovery uses the port's)"},
    {"units", OptionType::kChoice, "g", "unit of the accel columns", "counts|g|mps2"},
    {"time", OptionType::kChoice, "s", "unit of the time column", "s|ms|us"},
    {"counts_per_g", OptionType::kNumber, "0", "nominal sensitivity with units=counts"},
    {"rate", OptionType::kUnsigned, "0", "nominal sample rate in Hz (0 = unknown)"},
    {"probe_ms", OptionType::kInteger, "1000", "wait this long for a parsable line when opening (0 = skip)"},
}};

bool match(std::span<const std::uint8_t> received) {
  std::string_view text(reinterpret_cast<const char*>(received.data()), received.size());
  const std::size_t first = text.find('\n');
  if (first == std::string_view::npos) return false;
  text.remove_prefix(first + 1);
  int parsed = 0;
  for (std::size_t nl = text.find('\n'); nl != std::string_view::npos; nl = text.find('\n')) {
    if (recognise_text_line(text.substr(0, nl))) ++parsed;
    text.remove_prefix(nl + 1);
  }
  return parsed >= 2;
}

TextStreamOptions text_options(const FamilyOptions& options) {
  TextStreamOptions opt;
  opt.serial = options.text("serial");
  const std::string units = options.text("units");
  opt.format.units = units == "counts" ? TextUnits::kCounts : units == "mps2" ? TextUnits::kMps2 : TextUnits::kG;
  const std::string time = options.text("time");
  opt.format.time_units = time == "ms"   ? TextTimeUnits::kMillis
                          : time == "us" ? TextTimeUnits::kMicros
                                         : TextTimeUnits::kSeconds;
  opt.format.counts_per_g = options.number("counts_per_g");
  opt.rate_hz = options.unsigned_value("rate");
  opt.probe_timeout_ms = options.integer("probe_ms");
  return opt;
}

Result<std::unique_ptr<Device>> open(std::unique_ptr<Transport> transport, const FamilyOptions& options) {
  return open_text_stream_device(std::move(transport), text_options(options));
}

Result<void> check(const FamilyOptions& options) {
  return check_text_stream_options(text_options(options));
}

}  // namespace

extern const FamilyDescriptor kFamily;
const FamilyDescriptor kFamily{
    .name = "text-stream",
    .summary = "read-only line-based text samples (ax,ay,az, t,ax,ay,az, six-axis, i2cdevlib a/g, labelled)",
    .options = kOptions,
    .probe = {.listen_match = &match, .listen_ms = 600},
    .open = &open,
    .check_options = &check,
};

}  // namespace calib::drivers::text_stream
