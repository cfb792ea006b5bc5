// SPDX-License-Identifier: MIT
// HID transport of the wire protocol (spec: proto/wire/hid.md): the same COBS byte stream
// as serial/USB bulk, carried in 64-byte reports
//   [0] report id 0x01 | [1] length L (1..62) | [2 .. 2+L) stream bytes | zero padding.
// Reassembly is concatenation: the data of consecutive reports is fed, in order, into the
// one FrameDecoder of the device, so frames may span reports and a report may hold the end
// of one frame and the start of the next. Pure functions, no I/O.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <span>
#include <vector>

#include "calib/proto/wire.hpp"
#include "calib/result.hpp"

namespace calib::proto {

inline constexpr std::size_t kHidReportSize = 64;
inline constexpr std::uint8_t kHidReportId = 0x01;
inline constexpr std::size_t kHidMaxData = kHidReportSize - 2;  // 62

using HidReport = std::array<std::uint8_t, kHidReportSize>;

// Fills `report` with up to 62 bytes from the front of `stream` (id, length, data, zero
// padding) and returns how many stream bytes it took; 0 (and no report) for an empty stream.
std::size_t hid_pack_report(std::span<const std::uint8_t> stream, HidReport& report) noexcept;

// Splits a whole byte stream (one or more encoded frames) into as many reports as needed.
std::vector<HidReport> hid_pack_stream(std::span<const std::uint8_t> stream);

// Checks one received report and returns a view of its stream bytes inside `report`.
// Errors (kProtocol): size other than 64, report id other than 0x01, length 0 or > 62,
// non-zero padding after the data.
Result<std::span<const std::uint8_t>> hid_unpack_report(std::span<const std::uint8_t> report);

// Receiver step: unpacks `report` and feeds its bytes to `decoder`. A bad report is
// dropped and the decoder reset, so a frame that lost a piece is discarded instead of
// being spliced with the bytes of the next report (its CRC would reject it anyway; the
// reset makes the loss visible at once and keeps the next frame intact).
template <typename Sink>
Result<void> hid_feed_report(std::span<const std::uint8_t> report, FrameDecoder& decoder, Sink&& sink) {
  auto data = hid_unpack_report(report);
  if (!data) {
    decoder.reset();
    return std::unexpected(data.error());
  }
  decoder.feed(*data, sink);
  return {};
}

}  // namespace calib::proto
