// SPDX-License-Identifier: MIT
// The "text-stream" device family: a generic line-based accelerometer stream
// ("ax,ay,az" or "t,ax,ay,az" per line, or a hobby layout recognise_text_line() names;
// comma, space, tab or semicolon separated; values
// in counts, g or m/s² as configured). Read-only: no identity, no flash, so the serial
// number comes from configuration and calibration stays host-side (exported by tools).
//
// Samples are converted to int32 fixed point: for g and m/s² input 1e6 counts per g
// (Capabilities::counts_per_g = 1e6); for counts input the values pass through and
// counts_per_g is the configured nominal sensitivity.
#pragma once

#include <array>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <string_view>

#include "calib/drivers/device.hpp"
#include "calib/drivers/transport.hpp"
#include "calib/drivers/units.hpp"

namespace calib::drivers {

enum class TextUnits : std::uint8_t { kCounts, kG, kMps2 };
enum class TextTimeUnits : std::uint8_t { kSeconds, kMillis, kMicros };

inline constexpr double kTextFixedCountsPerG = 1e6;

struct TextFormat {
  TextUnits units = TextUnits::kG;
  TextTimeUnits time_units = TextTimeUnits::kSeconds;
  double counts_per_g = 0.0;  // nominal sensitivity when units == kCounts (0 = unknown)
};

struct TextLine {
  std::optional<double> t;  // in the configured time unit
  std::array<double, 3> accel{};
};

// Parses one line (without its terminator). kNotFound for a blank or '#' comment line,
// kProtocol for anything else that is not 3 or 4 finite numbers.
Result<TextLine> parse_text_line(std::string_view line);

// The hobby layouts recognise_text_line() accepts beyond parse_text_line()'s 3/4 numbers.
enum class TextLayout : std::uint8_t {
  kXyz,          // ax ay az
  kTimeXyz,      // t ax ay az
  kSixAxis,      // ax ay az gx gy gz (the common Arduino sketch)
  kTimeSixAxis,  // t ax ay az gx gy gz
  kI2cdevlibAg,  // i2cdevlib MPU6050_raw: "a/g:\tax\tay\taz\tgx\tgy\tgz"
  kLabelled,     // "ax:296 ay:-442 az:17344" (':' or '=', any order, optional gx/gy/gz and t)
};
std::string_view text_layout_name(TextLayout layout) noexcept;

struct RecognisedLine {
  TextLayout layout = TextLayout::kXyz;
  TextLine line;
  std::optional<std::array<double, 3>> gyro;  // in the sender's units
};

// Like parse_text_line, plus the hobby layouts above; kNotFound also for a header line of
// labels only ("ax,ay,az,gx,gy,gz"), kProtocol for anything else unrecognised.
Result<RecognisedLine> recognise_text_line(std::string_view line);

// A hint when the magnitude of a (still) sample contradicts the configured units: counts
// sent without units=counts (with the nearest usual counts/g), g read as m/s² or the
// reverse, or counts_per_g off by more than 2×. nullopt when the magnitude fits.
std::optional<std::string> text_units_hint(const std::array<double, 3>& accel, const TextFormat& format);

// Converts parsed accel to the fixed-point counts stored in Sample::accel.
Result<std::array<std::int32_t, 3>> text_accel_to_fixed(const TextLine& line, const TextFormat& format);
// Converts a parsed time to µs (nullopt when the line had none or it is negative).
std::optional<std::uint64_t> text_time_to_us(const TextLine& line, const TextFormat& format);

// counts_per_g reported in Capabilities for this format.
double text_counts_per_g(const TextFormat& format);

struct TextStreamOptions {
  TextFormat format;
  std::string serial;  // required: the stream carries no identity
  std::string vendor = "generic";
  std::string model = "text-stream";
  std::uint32_t rate_hz = 0;    // nominal rate if known (0 = unknown)
  int probe_timeout_ms = 1000;  // wait this long for one parsable line; 0 = skip the check
};

// What the options alone rule out: no serial, units=counts without counts_per_g.
Result<void> check_text_stream_options(const TextStreamOptions& options);
Result<std::unique_ptr<Device>> open_text_stream_device(std::unique_ptr<Transport> transport,
                                                        TextStreamOptions options);

}  // namespace calib::drivers
