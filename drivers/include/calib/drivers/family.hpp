// SPDX-License-Identifier: MIT
// What a device family declares about itself, in the style of libsigrok's per-driver struct:
// a descriptor with its name, summary, typed options (with defaults), the USB ids and port
// patterns it claims, a cheap bounded probe, and open(). The registry is a list of these
// (drivers/family_list.cpp, one line per family); spec validation, the probe chain of
// discovery and docs all read the descriptors, so adding a family is one folder plus one line.
// drivers/_template/README.md lists the steps.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <string>
#include <string_view>

#include "calib/drivers/device.hpp"
#include "calib/drivers/device_spec.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers {

enum class OptionType : std::uint8_t {
  kString,    // any text
  kUnsigned,  // decimal, fits std::uint32_t
  kInteger,   // decimal, fits int
  kNumber,    // a finite double
  kBool,      // 1/0, true/false, yes/no
  kHex,       // hexadecimal byte, optional 0x prefix
  kChoice,    // one of OptionSpec::choices ("a|b|c")
};

struct OptionSpec {
  std::string_view key;
  OptionType type = OptionType::kString;
  std::string_view default_value;  // used when the spec does not give the option
  std::string_view summary;
  std::string_view choices = {};  // kChoice: '|'-separated values
};

// Checks a value a spec gives an option against its OptionSpec; the error names the option
// ("option baud=fast is not a number").
Result<void> check_option_value(const OptionSpec& option, std::string_view value);

// A spec's options resolved against a family's (and the transport's) option list: every key
// is declared, every value has its type, absent options read as their defaults.
class FamilyOptions {
 public:
  static Result<FamilyOptions> resolve(const DeviceSpec& spec, std::span<const OptionSpec> family_options);

  std::string text(std::string_view key) const;
  std::uint32_t unsigned_value(std::string_view key) const;
  int integer(std::string_view key) const;
  double number(std::string_view key) const;
  bool flag(std::string_view key) const;
  std::uint8_t hex_byte(std::string_view key) const;
  bool given(std::string_view key) const;  // the spec named it (not a default)
  const DeviceSpec& spec() const { return spec_; }

 private:
  FamilyOptions(DeviceSpec spec, std::span<const OptionSpec> family_options)
      : spec_(std::move(spec)), family_options_(family_options) {}
  const OptionSpec* find(std::string_view key) const;
  std::string raw(std::string_view key) const;
  DeviceSpec spec_;
  std::span<const OptionSpec> family_options_;
};

// How a family recognises its device on a port nobody named: passively (bytes the device
// sends unasked: HEARTBEATs, data messages, text lines; nothing is written), by a query (a
// ping, a register read, GET_INFO), or both (listening first). A family with neither is only
// opened when a spec names it (family=...).
struct ProbeSpec {
  // Passive: true when `received` (everything read in the listening window so far)
  // identifies the family. listen_ms bounds it.
  bool (*listen_match)(std::span<const std::uint8_t> received) = nullptr;
  int listen_ms = 0;
  // Query: writes the query bytes into `out` (up to 512), returns how many; re-sent every
  // resend_ms (0: once) within query_ms. Runs only after every passive probe failed.
  std::size_t (*query)(std::span<std::uint8_t> out) = nullptr;
  // True when `received` (everything read since this family's query was sent) is its reply.
  bool (*reply_match)(std::span<const std::uint8_t> received) = nullptr;
  int query_ms = 0;
  int resend_ms = 0;

  bool listens() const { return listen_match != nullptr && listen_ms > 0; }
  bool queries() const { return query != nullptr && reply_match != nullptr && query_ms > 0; }
};

struct UsbId {
  std::uint16_t vendor_id = 0;
  std::uint16_t product_id = 0;  // 0: any product of the vendor
};

struct FamilyDescriptor {
  std::string_view name = {};     // registry name, the spec's family= value
  std::string_view summary = {};  // one line for docs and `calibctl`
  std::span<const OptionSpec> options = {};
  std::span<const UsbId> usb_ids = {};                   // a port with one of these ids is probed for this family first
  std::span<const std::string_view> port_patterns = {};  // fnmatch(3) patterns of port paths claimed first
  ProbeSpec probe = {};
  // Opens the device on an open transport; runs the family's own identification
  // (e.g. GET_INFO) and fails with a reason when the device does not answer as expected.
  Result<std::unique_ptr<Device>> (*open)(std::unique_ptr<Transport> transport, const FamilyOptions& options) = nullptr;
  // Optional: what the options alone show can never open (text-stream without serial=, or
  // units=counts without counts_per_g), checked before any port is touched so that such a
  // spec is refused with this reason instead of retried (registry.hpp check_device_spec).
  Result<void> (*check_options)(const FamilyOptions& options) = nullptr;
};

using FamilyList = std::span<const FamilyDescriptor* const>;

// Options every spec may give whatever its family (transport and selection): family, baud,
// rtscts, interface, ep_in, ep_out, detach.
std::span<const OptionSpec> transport_options();

}  // namespace calib::drivers
