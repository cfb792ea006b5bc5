// SPDX-License-Identifier: MIT
// The MAVLink family descriptor (ArduPilot and PX4 flight controllers): options, probe and
// open (see calib/drivers/family.hpp). Probe: listening only (nothing written):
// mavlink::Probe wants a HEARTBEAT whose autopilot field is ArduPilot (3) or PX4 (12); boards
// send it at 1 Hz, so the window is 1.1 s: one heartbeat period plus margin, short because
// the chain's listening window is as long as its longest listener for every port (a lost
// heartbeat leaves the port unidentified in that pass). One device per spec: the IMU
// instance `imu` (default 0, the first IMU); a board's other instances need a spec each.
#include "calib/drivers/family.hpp"

#include <array>

#include "mavlink/mavlink_device.hpp"
#include "mavlink/probe.hpp"

namespace calib::drivers::mavlink {
namespace {

constexpr std::array<OptionSpec, 5> kOptions = {{
    {"serial", OptionType::kString, "", "serial number (default: <autopilot>-<sysid>-imu<n>-<accel id>)"},
    {"imu", OptionType::kInteger, "0", "IMU instance of the board (0..2)"},
    {"rate", OptionType::kUnsigned, "100", "IMU message rate requested with SET_MESSAGE_INTERVAL, Hz"},
    {"counts_per_g", OptionType::kNumber, "1000000", "fixed point of the de-calibrated accel samples (counts per g)"},
    {"reply_ms", OptionType::kInteger, "1000", "reply timeout of a request (re-sent 3 times within it)"},
}};

bool listen_match(std::span<const std::uint8_t> received) {
  Probe p(received.size() + 1);
  const ProbeVerdict v = p.feed(received).verdict;
  return v == ProbeVerdict::kArduPilot || v == ProbeVerdict::kPx4;
}

Result<std::unique_ptr<Device>> open(std::unique_ptr<Transport> transport, const FamilyOptions& options) {
  MavlinkOptions o;
  o.serial = options.text("serial");
  o.imu = options.integer("imu");
  o.rate_hz = options.unsigned_value("rate");
  o.counts_per_g = options.number("counts_per_g");
  o.reply_ms = options.integer("reply_ms");
  return open_mavlink_device(std::move(transport), std::move(o));
}

}  // namespace

extern const FamilyDescriptor kFamily;
const FamilyDescriptor kFamily{
    .name = "mavlink",
    .summary = "MAVLink flight controller IMU (ArduPilot, PX4): one IMU instance per device",
    .options = kOptions,
    .probe = {.listen_match = &listen_match, .listen_ms = 1100},
    .open = &open,
};

}  // namespace calib::drivers::mavlink
