// SPDX-License-Identifier: MIT
// HID report packing and unpacking (see calib/proto/hid_report.hpp and proto/wire/hid.md).
//
// A receiver may get short reads, reports from another interface or report id, a length
// byte corrupted in transit, or stale padding. Every report is checked before a single
// byte reaches the stream decoder: exact size, report id, 1 ≤ length ≤ 62, zero padding.
#include "calib/proto/hid_report.hpp"

#include <algorithm>

namespace calib::proto {

std::size_t hid_pack_report(std::span<const std::uint8_t> stream, HidReport& report) noexcept {
  const std::size_t n = std::min(stream.size(), kHidMaxData);
  if (n == 0) {
    return 0;
  }
  report.fill(0);
  report[0] = kHidReportId;
  report[1] = static_cast<std::uint8_t>(n);
  std::copy_n(stream.begin(), n, report.begin() + 2);
  return n;
}

std::vector<HidReport> hid_pack_stream(std::span<const std::uint8_t> stream) {
  std::vector<HidReport> reports;
  reports.reserve((stream.size() + kHidMaxData - 1) / kHidMaxData);
  while (!stream.empty()) {
    HidReport r{};
    stream = stream.subspan(hid_pack_report(stream, r));
    reports.push_back(r);
  }
  return reports;
}

Result<std::span<const std::uint8_t>> hid_unpack_report(std::span<const std::uint8_t> report) {
  if (report.size() != kHidReportSize) {
    return fail(ErrorCode::kProtocol, "hid: report of " + std::to_string(report.size()) + " bytes, expected 64");
  }
  if (report[0] != kHidReportId) {
    return fail(ErrorCode::kProtocol, "hid: report id " + std::to_string(report[0]) + ", expected 1");
  }
  const std::size_t len = report[1];
  if (len == 0 || len > kHidMaxData) {
    return fail(ErrorCode::kProtocol, "hid: length " + std::to_string(len) + " outside 1..62");
  }
  const auto padding = report.subspan(2 + len);
  if (std::any_of(padding.begin(), padding.end(), [](std::uint8_t b) { return b != 0; })) {
    return fail(ErrorCode::kProtocol, "hid: non-zero padding after the data");
  }
  return report.subspan(2, len);
}

}  // namespace calib::proto
