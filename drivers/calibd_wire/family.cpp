// SPDX-License-Identifier: MIT
// The calibd-wire family descriptor: options, probe and open (see calib/drivers/family.hpp).
// Probe: a query (a lone 0x00 delimiter then GET_INFO, seq 0); the port is calibd-wire when
// a well-formed INFO frame comes back; re-sent every 250 ms within a 1 s budget, like the
// open's GET_INFO retries, for a device still booting. It runs after every listening probe
// has failed, because it writes to the port.
#include "calib/drivers/family.hpp"

#include <algorithm>
#include <array>

#include "calib/drivers/wire_device.hpp"
#include "calib/proto/wire.hpp"

namespace calib::drivers::calibd_wire {
namespace {

constexpr std::array<OptionSpec, 1> kOptions = {{
    {"probe_ms", OptionType::kInteger, "250", "timeout of each GET_INFO attempt when opening"},
}};

std::size_t query(std::span<std::uint8_t> out) {
  proto::EncodedFrame frame{};
  auto n = proto::encode_frame(proto::MsgType::kGetInfo, 0, {}, frame);
  if (!n || *n + 1 > out.size()) return 0;
  out[0] = 0;  // terminates any partial frame the device holds
  std::copy_n(frame.begin(), *n, out.begin() + 1);
  return *n + 1;
}

bool match(std::span<const std::uint8_t> received) {
  proto::FrameDecoder decoder;
  bool info = false;
  decoder.feed(received, [&](const proto::FrameView& f) {
    if (f.header.type == proto::MsgType::kInfo && proto::parse_info(f.payload)) info = true;
  });
  return info;
}

Result<std::unique_ptr<Device>> open(std::unique_ptr<Transport> transport, const FamilyOptions& options) {
  WireOptions opt;
  opt.probe_timeout_ms = options.integer("probe_ms");
  return open_wire_device(std::move(transport), opt);
}

}  // namespace

extern const FamilyDescriptor kFamily;
const FamilyDescriptor kFamily{
    .name = "calibd-wire",
    .summary = "calibd wire protocol v1 (proto/wire) over serial, USB bulk or HID",
    .options = kOptions,
    .probe = {.query = &query, .reply_match = &match, .query_ms = 1000, .resend_ms = 250},
    .open = &open,
};

}  // namespace calib::drivers::calibd_wire
