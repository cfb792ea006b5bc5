// SPDX-License-Identifier: MIT
// The registry: the list of device families (drivers/family_list.cpp, no self-registering
// statics) and the one entry point that turns a DeviceSpec into an opened Device.
//
// A spec's transport follows from its kind (tty → serial, usb → libusb bulk, hid → hidapi,
// text → serial or plain file). Its family is the "family" option; without one, a text: spec
// is "text-stream" and every other spec is identified by the probe chain (probe_chain.hpp).
// Tests pass their own list (with_families) to add a test-only family.
#pragma once

#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "calib/drivers/device.hpp"
#include "calib/drivers/device_spec.hpp"
#include "calib/drivers/family.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers {

// The built-in families, in probe order.
FamilyList device_families();
// `extra` ahead of the built-in families (extra probes are tried first).
std::vector<const FamilyDescriptor*> with_families(std::initializer_list<const FamilyDescriptor*> extra);

const FamilyDescriptor* find_family(std::string_view name, FamilyList families = device_families());

// Checks every option key of `spec` against the transport options and the options of its
// family (or of any family in `families` when it names none), and every value of the named
// family's options against its type.
Result<void> validate_spec_options(const DeviceSpec& spec, FamilyList families = device_families());

// Everything `spec` alone decides, before any port is opened: validate_spec_options, the
// family (named, or text-stream for a text: spec) exists, the values of its options have
// their types and pass the family's check_options. A failure means the spec can never open
// (the daemon refuses it instead of retrying); success says nothing about the port.
Result<void> check_device_spec(const DeviceSpec& spec, FamilyList families = device_families());

// The transport a spec names (not yet opened).
Result<std::unique_ptr<Transport>> make_transport(const DeviceSpec& spec);

// Transport + family (named, implied by a text: spec, or found by the probe chain) + open.
// Errors name the spec.
Result<std::unique_ptr<Device>> open_device(const DeviceSpec& spec, FamilyList families = device_families());

// Opens `family` on an already-open transport (used after the probe chain identified it).
Result<std::unique_ptr<Device>> open_family(const FamilyDescriptor& family, std::unique_ptr<Transport> transport,
                                            const DeviceSpec& spec);

}  // namespace calib::drivers
