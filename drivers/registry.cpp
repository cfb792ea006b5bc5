// The device family table and spec → transport → device assembly (see registry.hpp).
// Option values are validated here, so a bad "baud=fast" is an error naming the option.
#include "calib/drivers/registry.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <array>
#include <charconv>
#include <cstdlib>

#include "calib/drivers/hid_transport.hpp"
#include "calib/drivers/text_stream.hpp"
#include "calib/drivers/usb_transport.hpp"
#include "calib/drivers/wire_device.hpp"

namespace calib::drivers {
namespace {

template <typename T>
Result<T> number_option(const DeviceSpec& spec, const std::string& key, T fallback, int base = 10) {
  auto it = spec.options.find(key);
  if (it == spec.options.end()) return fallback;
  std::string_view s = it->second;
  if (base == 16 && (s.starts_with("0x") || s.starts_with("0X"))) s.remove_prefix(2);
  T v{};
  auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v, base);
  if (ec != std::errc() || p != s.data() + s.size() || s.empty()) {
    return fail(ErrorCode::kInvalidArgument, "option " + key + "=" + it->second + " is not a number");
  }
  return v;
}

Result<double> double_option(const DeviceSpec& spec, const std::string& key, double fallback) {
  auto it = spec.options.find(key);
  if (it == spec.options.end()) return fallback;
  double v = 0.0;
  auto [p, ec] = std::from_chars(it->second.data(), it->second.data() + it->second.size(), v);
  if (ec != std::errc() || p != it->second.data() + it->second.size()) {
    return fail(ErrorCode::kInvalidArgument, "option " + key + "=" + it->second + " is not a number");
  }
  return v;
}

Result<bool> bool_option(const DeviceSpec& spec, const std::string& key) {
  const std::string v = spec.option(key, "0");
  if (v == "1" || v == "true" || v == "yes") return true;
  if (v == "0" || v == "false" || v == "no") return false;
  return fail(ErrorCode::kInvalidArgument, "option " + key + "=" + v + " is not a boolean");
}

Result<LineParams> line_params(const DeviceSpec& spec) {
  LineParams p;
  auto baud = number_option<std::uint32_t>(spec, "baud", p.baud);
  if (!baud) return std::unexpected(baud.error());
  auto rtscts = bool_option(spec, "rtscts");
  if (!rtscts) return std::unexpected(rtscts.error());
  p.baud = *baud;
  p.rtscts = *rtscts;
  return p;
}

Result<std::unique_ptr<Device>> open_wire(std::unique_ptr<Transport> transport, const DeviceSpec& spec) {
  WireOptions opt;
  auto probe = number_option<int>(spec, "probe_ms", opt.probe_timeout_ms);
  if (!probe) return std::unexpected(probe.error());
  opt.probe_timeout_ms = *probe;
  return open_wire_device(std::move(transport), opt);
}

Result<std::unique_ptr<Device>> open_text(std::unique_ptr<Transport> transport, const DeviceSpec& spec) {
  TextStreamOptions opt;
  opt.serial = spec.option("serial");
  const std::string units = spec.option("units", "g");
  if (units == "g") {
    opt.format.units = TextUnits::kG;
  } else if (units == "mps2") {
    opt.format.units = TextUnits::kMps2;
  } else if (units == "counts") {
    opt.format.units = TextUnits::kCounts;
  } else {
    return fail(ErrorCode::kInvalidArgument, "option units=" + units + " (expected counts, g or mps2)");
  }
  const std::string time = spec.option("time", "s");
  if (time == "s") {
    opt.format.time_units = TextTimeUnits::kSeconds;
  } else if (time == "ms") {
    opt.format.time_units = TextTimeUnits::kMillis;
  } else if (time == "us") {
    opt.format.time_units = TextTimeUnits::kMicros;
  } else {
    return fail(ErrorCode::kInvalidArgument, "option time=" + time + " (expected s, ms or us)");
  }
  auto cpg = double_option(spec, "counts_per_g", 0.0);
  auto rate = number_option<std::uint32_t>(spec, "rate", 0);
  auto probe = number_option<int>(spec, "probe_ms", opt.probe_timeout_ms);
  if (!cpg) return std::unexpected(cpg.error());
  if (!rate) return std::unexpected(rate.error());
  if (!probe) return std::unexpected(probe.error());
  opt.format.counts_per_g = *cpg;
  opt.rate_hz = *rate;
  opt.probe_timeout_ms = *probe;
  return open_text_stream_device(std::move(transport), std::move(opt));
}

constexpr std::array<FamilyEntry, 2> kFamilies = {{
    {"calibd-wire", "calibd wire protocol v1 (proto/wire) over serial, USB bulk or HID", &open_wire},
    {"text-stream", "read-only line-based text samples (ax,ay,az or t,ax,ay,az)", &open_text},
}};

// A text: path that is not a tty (a recording, a FIFO) is read as a plain file.
Result<std::unique_ptr<Transport>> text_transport(const DeviceSpec& spec) {
  struct stat st{};
  if (::stat(spec.path.c_str(), &st) != 0) return fail(ErrorCode::kNotFound, spec.path + ": no such file");
  if (S_ISCHR(st.st_mode)) {
    auto lp = line_params(spec);
    if (!lp) return std::unexpected(lp.error());
    return make_serial_transport(spec.path, *lp);
  }
  const int fd = ::open(spec.path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) return fail(ErrorCode::kIo, spec.path + ": cannot open");
  return make_fd_transport(fd, spec.path);
}

}  // namespace

std::span<const FamilyEntry> device_families() { return kFamilies; }

const FamilyEntry* find_family(std::string_view name) {
  for (const auto& f : kFamilies) {
    if (f.name == name) return &f;
  }
  return nullptr;
}

Result<std::unique_ptr<Transport>> make_transport(const DeviceSpec& spec) {
  switch (spec.kind) {
    case SpecKind::kTty: {
      auto lp = line_params(spec);
      if (!lp) return std::unexpected(lp.error());
      return make_serial_transport(spec.path, *lp);
    }
    case SpecKind::kHid: return make_hid_transport(spec.path);
    case SpecKind::kText: return text_transport(spec);
    case SpecKind::kUsb: {
      UsbBulkOptions opt;
      opt.vendor_id = spec.vendor_id;
      opt.product_id = spec.product_id;
      opt.serial = spec.usb_serial;
      auto iface = number_option<int>(spec, "interface", opt.interface_number);
      auto ep_in = number_option<std::uint8_t>(spec, "ep_in", opt.endpoint_in, 16);
      auto ep_out = number_option<std::uint8_t>(spec, "ep_out", opt.endpoint_out, 16);
      auto detach = bool_option(spec, "detach");
      if (!iface) return std::unexpected(iface.error());
      if (!ep_in) return std::unexpected(ep_in.error());
      if (!ep_out) return std::unexpected(ep_out.error());
      if (!detach) return std::unexpected(detach.error());
      opt.interface_number = *iface;
      opt.endpoint_in = *ep_in;
      opt.endpoint_out = *ep_out;
      opt.detach_kernel_driver = *detach;
      return make_usb_transport(opt);
    }
  }
  return fail(ErrorCode::kInternal, "unknown spec kind");
}

Result<std::unique_ptr<Device>> open_device(const DeviceSpec& spec) {
  const std::string family = spec.option("family", spec.kind == SpecKind::kText ? "text-stream" : "calibd-wire");
  const FamilyEntry* entry = find_family(family);
  const std::string name = format_device_spec(spec);
  if (entry == nullptr) return fail(ErrorCode::kInvalidArgument, name + ": unknown family '" + family + "'");
  auto transport = make_transport(spec);
  if (!transport) return fail(transport.error().code, name + ": " + transport.error().message);
  if (auto r = (*transport)->open(); !r) return fail(r.error().code, name + ": " + r.error().message);
  auto dev = entry->open(std::move(*transport), spec);
  if (!dev) return fail(dev.error().code, name + ": " + dev.error().message);
  return dev;
}

}  // namespace calib::drivers
