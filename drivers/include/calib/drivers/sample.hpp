// SPDX-License-Identifier: MIT
// One accelerometer (and optional gyro/temperature) sample as every device family delivers
// it into the daemon's ring, independent of any wire format: families decode their own
// packets and fill this struct; the daemon never sees a family's types.
#pragma once

#include <array>
#include <cstdint>

#include "calib/drivers/spsc_ring.hpp"

namespace calib::drivers {

// Bits of Sample::flags.
inline constexpr std::uint8_t kSampleHasGyro = 0x01;
inline constexpr std::uint8_t kSampleHasTemp = 0x02;
inline constexpr std::uint8_t kSampleCalibrated = 0x04;  // accel in µm/s² instead of counts

struct Sample {
  std::uint32_t seq = 0;                // per-device sample sequence number (wraps at 2^32)
  std::uint64_t t_us = 0;               // device timestamp (or host arrival time), µs
  std::array<std::int32_t, 3> accel{};  // raw counts, or µm/s² with kSampleCalibrated
  std::array<std::int32_t, 3> gyro{};   // raw counts (valid with kSampleHasGyro)
  std::int16_t temp_centi_c = 0;        // 0.01 °C (valid with kSampleHasTemp)
  std::uint8_t flags = 0;
  bool operator==(const Sample&) const = default;
};

using SampleRing = SpscRing<Sample>;

}  // namespace calib::drivers
