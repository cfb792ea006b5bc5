// SPDX-License-Identifier: MIT
// x-IMU3 probe classifier (see probe.hpp).
#include "x_imu3/probe.hpp"

#include "x_imu3/data_messages.hpp"

namespace calib::drivers::ximu3 {

std::vector<std::uint8_t> ping_command() {
  return encode_command("ping");
}

ProbeResult Probe::feed(std::span<const std::uint8_t> bytes) {
  if (result_.verdict != ProbeVerdict::kNeedMore) return result_;
  seen_ += bytes.size();
  splitter_.feed(bytes, [&](std::span<const std::uint8_t> m) {
    const bool first = std::exchange(first_, false);
    if (result_.verdict != ProbeVerdict::kNeedMore || m.empty()) return;
    if (message_kind(m) == MessageKind::kCommand) {
      if (auto r = parse_response(m); r && match_response(*r, "ping")) {
        if (auto p = parse_ping(*r)) {
          result_.ping = *p;
          result_.verdict = ProbeVerdict::kXImu3;
          return;
        }
      }
    } else if (parse_data(m)) {
      ++result_.data_messages;
      return;
    }
    if (!first) ++result_.rejected;
  });
  if (result_.verdict == ProbeVerdict::kNeedMore && result_.data_messages >= kMinDataMessages &&
      result_.rejected < result_.data_messages) {
    result_.verdict = ProbeVerdict::kXImu3;
  }
  if (result_.verdict == ProbeVerdict::kNeedMore && seen_ >= budget_) result_.verdict = ProbeVerdict::kNotXImu3;
  return result_;
}

}  // namespace calib::drivers::ximu3
