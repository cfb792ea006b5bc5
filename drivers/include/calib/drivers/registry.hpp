// The explicit table of device families (no self-registering statics) and the one entry
// point that turns a DeviceSpec into an opened, probed Device.
//
// A spec's transport follows from its kind (tty → serial, usb → libusb bulk, hid → hidapi,
// text → serial or plain file); its family is the "family" option, else "text-stream" for
// text: specs and "calibd-wire" for everything else.
#pragma once

#include <memory>
#include <span>
#include <string_view>

#include "calib/drivers/device.hpp"
#include "calib/drivers/device_spec.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers {

struct FamilyEntry {
  std::string_view name;
  std::string_view summary;
  Result<std::unique_ptr<Device>> (*open)(std::unique_ptr<Transport> transport, const DeviceSpec& spec);
};

std::span<const FamilyEntry> device_families();
const FamilyEntry* find_family(std::string_view name);

// The transport a spec names (not yet opened).
Result<std::unique_ptr<Transport>> make_transport(const DeviceSpec& spec);

// Transport + family + probe. Errors name the spec.
Result<std::unique_ptr<Device>> open_device(const DeviceSpec& spec);

}  // namespace calib::drivers
