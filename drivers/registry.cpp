// SPDX-License-Identifier: MIT
// Spec → transport → family → device assembly (see registry.hpp). Option keys and values are
// checked against the descriptors' option lists, so a bad "baud=fast" is an error naming the
// option and a key no family declares is refused.
#include "calib/drivers/registry.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include "calib/drivers/hid_transport.hpp"
#include "calib/drivers/plausibility.hpp"
#include "calib/drivers/probe_chain.hpp"
#include "calib/drivers/usb_transport.hpp"

namespace calib::drivers {
namespace {

constexpr std::string_view kAutoFamily = "auto";  // family=auto: run the probe chain

Result<LineParams> line_params(const FamilyOptions& options) {
  LineParams p;
  p.baud = options.unsigned_value("baud");
  p.rtscts = options.flag("rtscts");
  return p;
}

// A text: path that is not a tty (a recording, a FIFO) is read as a plain file.
Result<std::unique_ptr<Transport>> text_transport(const DeviceSpec& spec, const FamilyOptions& options) {
  struct stat st {};
  if (::stat(spec.path.c_str(), &st) != 0) return fail(ErrorCode::kNotFound, spec.path + ": no such file");
  if (S_ISCHR(st.st_mode)) {
    auto lp = line_params(options);
    if (!lp) return std::unexpected(lp.error());
    return make_serial_transport(spec.path, *lp);
  }
  const int fd = ::open(spec.path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail(ErrorCode::kIo, spec.path + ": cannot open");
  return make_fd_transport(fd, spec.path);
}

std::string default_family(const DeviceSpec& spec) {
  return spec.option("family", spec.kind == SpecKind::kText ? "text-stream" : "calibd-wire");
}

}  // namespace

std::vector<const FamilyDescriptor*> with_families(std::initializer_list<const FamilyDescriptor*> extra) {
  std::vector<const FamilyDescriptor*> out(extra);
  const FamilyList builtin = device_families();
  out.insert(out.end(), builtin.begin(), builtin.end());
  return out;
}

const FamilyDescriptor* find_family(std::string_view name, FamilyList families) {
  for (const auto* f : families) {
    if (f->name == name) return f;
  }
  return nullptr;
}

Result<void> validate_spec_options(const DeviceSpec& spec, FamilyList families) {
  const std::string family = spec.option("family");
  if (!family.empty() && family != kAutoFamily) {
    const FamilyDescriptor* f = find_family(family, families);
    if (f == nullptr) return fail(ErrorCode::kInvalidArgument, "unknown family '" + family + "'");
    auto r = FamilyOptions::resolve(spec, f->options);
    if (!r) return std::unexpected(r.error());
    return {};
  }
  // No family named: every key must belong to the transport or to some family.
  for (const auto& [key, value] : spec.options) {
    bool known = false;
    for (const auto& o : transport_options()) known = known || o.key == key;
    for (const auto* f : families) {
      for (const auto& o : f->options) known = known || o.key == key;
    }
    if (!known) return fail(ErrorCode::kInvalidArgument, "unknown option '" + key + "'");
  }
  // Transport options are typed whatever the family.
  for (const auto& o : transport_options()) {
    if (auto it = spec.options.find(std::string(o.key)); it != spec.options.end() && o.key != "family") {
      if (auto c = check_option_value(o, it->second); !c) return c;
    }
  }
  return {};
}

Result<void> check_device_spec(const DeviceSpec& spec, FamilyList families) {
  if (auto v = validate_spec_options(spec, families); !v) return v;
  const std::string family = default_family(spec);
  if (family == kAutoFamily) return {};  // the probe chain decides at open
  const FamilyDescriptor* f = find_family(family, families);
  if (f == nullptr) return fail(ErrorCode::kInvalidArgument, "unknown family '" + family + "'");
  auto options = FamilyOptions::resolve(spec, f->options);
  if (!options) return std::unexpected(options.error());
  if (f->check_options != nullptr) return f->check_options(*options);
  return {};
}

Result<std::unique_ptr<Transport>> make_transport(const DeviceSpec& spec) {
  DeviceSpec transport_only = spec;
  std::erase_if(transport_only.options, [](const auto& kv) {
    for (const auto& o : transport_options()) {
      if (o.key == kv.first) return false;
    }
    return true;
  });
  auto opt = FamilyOptions::resolve(transport_only, {});
  if (!opt) return std::unexpected(opt.error());
  switch (spec.kind) {
    case SpecKind::kTty: {
      auto lp = line_params(*opt);
      if (!lp) return std::unexpected(lp.error());
      return make_serial_transport(spec.path, *lp);
    }
    case SpecKind::kHid:
      return make_hid_transport(spec.path);
    case SpecKind::kText:
      return text_transport(spec, *opt);
    case SpecKind::kUsb: {
      UsbBulkOptions usb;
      usb.vendor_id = spec.vendor_id;
      usb.product_id = spec.product_id;
      usb.serial = spec.usb_serial;
      usb.interface_number = opt->integer("interface");
      usb.endpoint_in = opt->hex_byte("ep_in");
      usb.endpoint_out = opt->hex_byte("ep_out");
      usb.detach_kernel_driver = opt->flag("detach");
      return make_usb_transport(usb);
    }
  }
  return fail(ErrorCode::kInternal, "unknown spec kind");
}

Result<std::unique_ptr<Device>> open_family(const FamilyDescriptor& family, std::unique_ptr<Transport> transport,
                                            const DeviceSpec& spec) {
  auto options = FamilyOptions::resolve(spec, family.options);
  if (!options) return std::unexpected(options.error());
  auto dev = family.open(std::move(transport), *options);
  if (!dev) return dev;
  // Declarations no real device makes (a rate of 4294967295 Hz, 1e-30 counts/g) are refused
  // here, at attach, instead of leaving a session waiting forever (plausibility.hpp).
  if (auto plausible = check_capabilities((*dev)->capabilities()); !plausible) {
    return std::unexpected(plausible.error());
  }
  return dev;
}

Result<std::unique_ptr<Device>> open_device(const DeviceSpec& spec, FamilyList families) {
  const std::string name = format_device_spec(spec);
  const std::string family = default_family(spec);
  const FamilyDescriptor* entry = nullptr;
  if (family != kAutoFamily) {
    entry = find_family(family, families);
    if (entry == nullptr) return fail(ErrorCode::kInvalidArgument, name + ": unknown family '" + family + "'");
  }
  if (auto v = check_device_spec(spec, families); !v) return fail(v.error().code, name + ": " + v.error().message);
  auto transport = make_transport(spec);
  if (!transport) return fail(transport.error().code, name + ": " + transport.error().message);
  if (auto r = (*transport)->open(); !r) return fail(r.error().code, name + ": " + r.error().message);
  if (entry == nullptr) {
    const PortHints hints{spec.path, spec.vendor_id, spec.product_id};
    const Identification id = identify_port(**transport, families, hints);
    if (id.family == nullptr) {
      return fail(id.gone ? ErrorCode::kDeviceGone : ErrorCode::kNotFound,
                  name + ": unidentified device (" + id.summary() + ")");
    }
    entry = id.family;
  }
  auto dev = open_family(*entry, std::move(*transport), spec);
  if (!dev) return fail(dev.error().code, name + ": " + dev.error().message);
  return dev;
}

}  // namespace calib::drivers
