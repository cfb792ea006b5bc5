// SPDX-License-Identifier: MIT
// The x-IMU3 family descriptor: options, probe and open (see calib/drivers/family.hpp).
// Probe: listening first (nothing written): ximu3::Probe wants kMinDataMessages data
// messages whose ids and argument counts fit the table, outnumbering rejected ones (the
// default 50 Hz Inertial stream decides within ~0.2 s); then, as a query only, the ping
// ({"ping":null}\n, a JSON line the other families' devices ignore), whose reply carries the
// serial number. No USB ids: x-io's are not published in the sources we hold.
#include "calib/drivers/family.hpp"

#include <algorithm>
#include <array>

#include "x_imu3/probe.hpp"
#include "x_imu3/ximu3_device.hpp"

namespace calib::drivers::ximu3 {
namespace {

constexpr std::array<OptionSpec, 3> kOptions = {{
    {"counts_per_g", OptionType::kNumber, "1000000", "fixed point of the de-calibrated accel samples (counts per g)"},
    {"reply_ms", OptionType::kInteger, "1000", "command echo timeout"},
    {"factory", OptionType::kBool, "0",
     "opt in to writing the accelerometer calibration in factory mode (x-io: misuse may damage the device)"},
}};

ProbeResult classify(std::span<const std::uint8_t> received) {
  Probe p(received.size() + 1);
  return p.feed(received);
}

bool listen_match(std::span<const std::uint8_t> received) {
  return classify(received).verdict == ProbeVerdict::kXImu3;
}

std::size_t query(std::span<std::uint8_t> out) {
  const auto cmd = ping_command();
  std::copy(cmd.begin(), cmd.end(), out.begin());
  return cmd.size();
}

bool reply_match(std::span<const std::uint8_t> received) {
  return classify(received).ping.has_value();
}

Result<std::unique_ptr<Device>> open(std::unique_ptr<Transport> transport, const FamilyOptions& options) {
  XImu3Options o;
  o.counts_per_g = options.number("counts_per_g");
  o.reply_ms = options.integer("reply_ms");
  o.factory = options.flag("factory");
  return open_ximu3_device(std::move(transport), o);
}

}  // namespace

}  // namespace calib::drivers::ximu3

namespace calib::drivers::x_imu3 {
extern const FamilyDescriptor kFamily;
const FamilyDescriptor kFamily{
    .name = "x-imu3",
    .summary = "x-io x-IMU3 (USB CDC / serial; JSON commands, binary or ASCII data messages)",
    .options = ximu3::kOptions,
    .probe = {.listen_match = &ximu3::listen_match,
              .listen_ms = 600,
              .query = &ximu3::query,
              .reply_match = &ximu3::reply_match,
              .query_ms = 600,
              .resend_ms = 200},
    .open = &ximu3::open,
};
}  // namespace calib::drivers::x_imu3
