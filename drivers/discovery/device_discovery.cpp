// SPDX-License-Identifier: MIT
// Device discovery (see discovery.hpp): arrivals from the HotplugMonitor are identified by
// the probe chain and opened through the registry on a worker thread, de-duplicated by serial
// (DeviceTracker) and posted as device events behind an eventfd. Problem: probing blocks (up to the
// probe timeout per port), so it must not run on the daemon's event loop; a device can be unplugged
// while being probed, and a node can stay present after its device died. Survives: probe failures
// (posted as kProbeFailed, or kUnidentified when no family recognised the port; neither is retried
// until the node reappears), duplicates (the second Device is closed), departures of never-attached
// locations (ignored), a device reporting gone() at a still-present node (detached, the location
// forgotten so a later healthy device there is probed again), the daemon dropping its Device
// (weak_ptr).
#include <poll.h>
#include <sys/eventfd.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <mutex>
#include <optional>
#include <thread>

#include "calib/drivers/discovery.hpp"
#include "calib/drivers/probe_chain.hpp"
#include "calib/drivers/registry.hpp"

namespace calib::drivers {
namespace {

class Discovery final : public DeviceDiscovery {
 public:
  Discovery(std::unique_ptr<HotplugMonitor> monitor, std::map<std::string, std::string> spec_options,
            FamilyList families)
      : monitor_(std::move(monitor)),
        spec_options_(std::move(spec_options)),
        families_(families.begin(), families.end()) {}

  ~Discovery() override {
    stop_.store(true);
    const std::uint64_t one = 1;
    [[maybe_unused]] auto w = ::write(wake_fd_, &one, sizeof one);
    if (thread_.joinable()) thread_.join();
    for (int fd : {wake_fd_, event_fd_}) {
      if (fd >= 0) ::close(fd);
    }
  }

  Result<void> start() {
    event_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    if (event_fd_ < 0 || wake_fd_ < 0) return fail(ErrorCode::kIo, "discovery: eventfd failed");
    thread_ = std::thread([this] { run(); });
    return {};
  }

  int fd() const noexcept override { return event_fd_; }

  std::vector<DeviceEvent> drain() override {
    std::lock_guard lock(mutex_);
    std::uint64_t v = 0;
    [[maybe_unused]] auto r = ::read(event_fd_, &v, sizeof v);
    std::vector<DeviceEvent> out;
    out.swap(pending_);
    return out;
  }

 private:
  struct Attached {
    std::string serial;
    std::string spec;
    std::weak_ptr<Device> device;
  };

  void post(DeviceEvent e) {
    std::lock_guard lock(mutex_);
    pending_.push_back(std::move(e));
    const std::uint64_t one = 1;
    [[maybe_unused]] auto w = ::write(event_fd_, &one, sizeof one);
  }

  void run() noexcept {
    try {
      while (!stop_.load()) {
        pollfd fds[2] = {{monitor_->fd(), POLLIN, 0}, {wake_fd_, POLLIN, 0}};
        ::poll(fds, 2, 200);
        if (stop_.load()) return;
        for (auto& ev : monitor_->drain()) {
          if (stop_.load()) return;
          if (ev.kind == LocationEventKind::kArrived) {
            on_arrived(ev.port);
          } else {
            on_departed(ev.port.location);
          }
        }
        check_gone();
      }
    } catch (...) {
      post({DeviceEventKind::kProbeFailed, {}, {}, false, nullptr, "discovery thread stopped on an exception", {}});
    }
  }

  void on_arrived(const PortCandidate& port) {
    if (attached_.contains(port.location)) return;  // duplicate arrival of an attached node
    auto spec = parse_device_spec(port.spec, families_);
    if (!spec) {
      post({DeviceEventKind::kProbeFailed, {}, port.spec, false, nullptr, spec.error().message, {}});
      return;
    }
    for (const auto& [k, v] : spec_options_) spec->options.emplace(k, v);
    std::optional<Result<std::unique_ptr<Device>>> dev;
    if (spec->options.contains("family")) {
      dev = open_device(*spec, families_);
    } else {
      dev = identify_and_open(port, *spec);
    }
    if (!dev) return;  // identify_and_open posted the event
    if (!*dev) {
      post(
          {DeviceEventKind::kProbeFailed, {}, port.spec, false, nullptr, dev->error().message, spec->option("family")});
      return;
    }
    std::shared_ptr<Device> shared = std::move(**dev);
    const std::string serial = shared->identity().serial;
    const auto verdict = tracker_.attach(port.location, serial);
    if (verdict == DeviceTracker::Verdict::kDuplicate) return;  // `shared` closes it
    attached_[port.location] = Attached{serial, port.spec, shared};
    const std::string family = shared->identity().family;
    post({DeviceEventKind::kAttached,
          serial,
          port.spec,
          verdict == DeviceTracker::Verdict::kReconnected,
          std::move(shared),
          {},
          family});
  }

  // Opens the port, runs the probe chain and opens the identified family on the same
  // transport. nullopt when it already posted kUnidentified or kProbeFailed itself.
  std::optional<Result<std::unique_ptr<Device>>> identify_and_open(const PortCandidate& port, DeviceSpec spec) {
    const std::string name = format_device_spec(spec);
    auto transport = make_transport(spec);
    if (transport) {
      if (auto r = (*transport)->open(); !r) transport = std::unexpected(r.error());
    }
    if (!transport) {
      post({DeviceEventKind::kProbeFailed, {}, port.spec, false, nullptr, name + ": " + transport.error().message, {}});
      return std::nullopt;
    }
    const PortHints hints{spec.path, port.usb_vendor_id, port.usb_product_id};
    const Identification id = identify_port(**transport, families_, hints);
    if (id.family == nullptr) {
      post({DeviceEventKind::kUnidentified,
            {},
            port.spec,
            false,
            nullptr,
            name + ": unidentified device (" + id.summary() + ")",
            {}});
      return std::nullopt;
    }
    const bool has_serial_option = std::any_of(id.family->options.begin(), id.family->options.end(),
                                               [](const OptionSpec& o) { return o.key == "serial"; });
    if (has_serial_option && !port.serial_hint.empty()) spec.options.emplace("serial", port.serial_hint);
    auto dev = open_family(*id.family, std::move(*transport), spec);
    if (!dev) {
      post({DeviceEventKind::kProbeFailed,
            {},
            port.spec,
            false,
            nullptr,
            name + ": identified as " + std::string(id.family->name) + ", but: " + dev.error().message,
            std::string(id.family->name)});
      return std::nullopt;
    }
    return dev;
  }

  void on_departed(const std::string& location) {
    auto serial = tracker_.detach(location);
    auto it = attached_.find(location);
    std::string spec = it != attached_.end() ? it->second.spec : std::string();
    if (it != attached_.end()) attached_.erase(it);
    if (serial) post({DeviceEventKind::kDetached, *serial, spec, false, nullptr, {}, {}});
  }

  void check_gone() {
    std::vector<std::string> dead;
    for (const auto& [loc, a] : attached_) {
      auto d = a.device.lock();
      if (!d || d->gone()) dead.push_back(loc);
    }
    for (const auto& loc : dead) {
      on_departed(loc);
      monitor_->forget(loc);
    }
  }

  std::unique_ptr<HotplugMonitor> monitor_;
  std::map<std::string, std::string> spec_options_;
  std::vector<const FamilyDescriptor*> families_;
  DeviceTracker tracker_;
  std::map<std::string, Attached> attached_;  // worker thread only
  int event_fd_ = -1;
  int wake_fd_ = -1;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::vector<DeviceEvent> pending_;
};

}  // namespace

Result<std::unique_ptr<DeviceDiscovery>> DeviceDiscovery::create(HotplugOptions options,
                                                                 std::map<std::string, std::string> spec_options,
                                                                 FamilyList families) {
  auto monitor = HotplugMonitor::create(std::move(options));
  if (!monitor) return std::unexpected(monitor.error());
  auto d = std::make_unique<Discovery>(std::move(*monitor), std::move(spec_options), families);
  if (auto r = d->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<DeviceDiscovery>(std::move(d));
}

}  // namespace calib::drivers
