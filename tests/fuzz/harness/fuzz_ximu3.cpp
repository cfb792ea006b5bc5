// SPDX-License-Identifier: MIT
// libFuzzer target: the x-IMU3 LF splitter, SLIP un-stuffing, both data-message encodings
// and the JSON command responses (ping, calibration settings). Split in two feeds at the
// first byte; no message handed out may exceed the splitter's bound.
#include <cstdlib>
#include <span>

#include "split_feed.hpp"
#include "x_imu3/commands.hpp"
#include "x_imu3/data_messages.hpp"
#include "x_imu3/framing.hpp"

namespace x3 = calib::drivers::ximu3;

namespace {

void on_message(std::span<const std::uint8_t> m) {
  if (m.size() > x3::kMaxMessageBytes) std::abort();
  switch (x3::message_kind(m)) {
    case x3::MessageKind::kCommand: {
      auto r = x3::parse_response(m);
      if (!r) break;
      (void)x3::match_response(*r, x3::kKeyOffset);
      (void)x3::parse_ping(*r);
      x3::AccelCalibration cal;
      if (x3::apply_calibration_response(*r, cal)) (void)x3::uncalibrate({0.0, 0.0, 1.0}, cal);
      break;
    }
    case x3::MessageKind::kBinary:
      (void)x3::unstuff(m);
      [[fallthrough]];
    default:
      if (auto d = x3::parse_data(m)) {
        if (auto s = x3::to_inertial(*d)) (void)x3::from_inertial(*s);
      }
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  x3::MessageSplitter splitter;
  calib::fuzz::feed_split_at_first_byte(data, size, splitter, on_message);
  return 0;
}
