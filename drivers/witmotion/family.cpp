// SPDX-License-Identifier: MIT
// The WitMotion family descriptor: options, probe and open (see calib/drivers/family.hpp).
// Probe: listening first (nothing written): witmotion::Probe wants kMinPackets valid 0x5x
// packets outnumbering checksum failures (the default 10 Hz stream decides within ~0.5 s);
// then, as a query only, a read of the version register (FF AA 27 2E 00), harmless to the
// other families' devices, whose 0x5F reply identifies the device. No USB ids: the bridges
// (CH340, CP210x) are generic.
#include "calib/drivers/family.hpp"

#include <array>

#include "witmotion/packets.hpp"
#include "witmotion/probe.hpp"
#include "witmotion/witmotion_device.hpp"

namespace calib::drivers::witmotion {
namespace {

constexpr std::array<OptionSpec, 4> kOptions = {{
    {"serial", OptionType::kString, "", "serial number (the protocol carries none; discovery uses the port's)"},
    {"offset_lsb_counts", OptionType::kNumber, "0", "counts per offset-register LSB, measured (0 = unknown)"},
    {"reply_ms", OptionType::kInteger, "500", "register-read reply timeout"},
    {"rate", OptionType::kChoice, "max", "max: raise RRATE to the highest the baud carries (saved); keep", "max|keep"},
}};

bool listen_match(std::span<const std::uint8_t> received) {
  Probe p(received.size() + 1);
  return p.feed(received).verdict == ProbeVerdict::kWitMotion;
}

std::size_t query(std::span<std::uint8_t> out) {
  const auto cmd = read_register(kRegVersion);
  std::copy(cmd.begin(), cmd.end(), out.begin());
  return cmd.size();
}

bool reply_match(std::span<const std::uint8_t> received) {
  Probe p(received.size() + 1);
  const ProbeResult r = p.feed(received);
  return r.verdict == ProbeVerdict::kWitMotion && r.version.has_value();
}

Result<std::unique_ptr<Device>> open(std::unique_ptr<Transport> transport, const FamilyOptions& options) {
  WitMotionOptions o;
  o.serial = options.text("serial");
  o.offset_lsb_counts = options.number("offset_lsb_counts");
  o.reply_ms = options.integer("reply_ms");
  o.max_rate = options.text("rate") == "max";
  return open_witmotion_device(std::move(transport), std::move(o));
}

}  // namespace

extern const FamilyDescriptor kFamily;
const FamilyDescriptor kFamily{
    .name = "witmotion",
    .summary = "WitMotion WT901/JY901/HWT905-class serial IMU (0x55 packets, FF AA registers)",
    .options = kOptions,
    .probe = {.listen_match = &listen_match,
              .listen_ms = 600,
              .query = &query,
              .reply_match = &reply_match,
              .query_ms = 500,
              .resend_ms = 200},
    .open = &open,
};

}  // namespace calib::drivers::witmotion
