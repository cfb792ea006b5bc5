// SPDX-License-Identifier: MIT
// Device pool: opener thread, ring draining and gone-detection (see device_pool.hpp).
#include "calib/pool/device_pool.hpp"

#include <spdlog/spdlog.h>

#include <chrono>
#include <exception>
#include <filesystem>

#include "calib/drivers/device_spec.hpp"
#include "calib/drivers/discovery.hpp"
#include "calib/drivers/registry.hpp"

namespace calib::pool {
namespace {

// Keeps the ring alive as long as anyone holds the device; the device is destroyed first.
struct Holder {
  std::unique_ptr<drivers::SampleRing> ring;
  std::shared_ptr<drivers::Device> device;
  ~Holder() { device.reset(); }
};

}  // namespace

DevicePool::DevicePool(runtime::EventLoop& loop, DevicePoolOptions options, DevicePoolCallbacks callbacks)
    : loop_(loop), options_(std::move(options)), callbacks_(std::move(callbacks)) {
  buffer_.resize(1024);
}

DevicePool::~DevicePool() {
  stop();
}

Result<void> DevicePool::start() {
  specs_.clear();
  refused_.clear();
  for (const auto& spec : options_.specs) {
    auto parsed = drivers::parse_device_spec(spec);
    const Result<void> ok =
        parsed ? drivers::check_device_spec(*parsed) : Result<void>(std::unexpected(parsed.error()));
    if (ok) {
      specs_.push_back(spec);
      continue;
    }
    spdlog::error("device {}: refused, it can never open as written: {} (not retried; fix the spec and restart calibd)",
                  spec, ok.error().message);
    refused_.push_back({spec, ok.error().message});
  }
  if (options_.discover) {
    drivers::HotplugOptions hotplug;
    hotplug.dirs = options_.discover_dirs;
    auto discovery = drivers::DeviceDiscovery::create(hotplug);
    if (!discovery) {
      spdlog::warn("device discovery unavailable: {}", discovery.error().message);
    } else {
      discovery_ = std::move(*discovery);
      auto added = loop_.add_fd(discovery_->fd(), EPOLLIN, [this](std::uint32_t) {
        for (const auto& ev : discovery_->drain()) on_discovery_event(ev);
      });
      if (!added) return std::unexpected(added.error());
    }
  }
  auto timer = loop_.add_timer(
      std::chrono::milliseconds(options_.poll_ms), [this] { drain(); }, true);
  if (!timer) return std::unexpected(timer.error());
  timer_ = *timer;
  opener_ = std::thread([this] { opener_main(); });
  return {};
}

void DevicePool::stop() {
  {
    std::lock_guard lock(mutex_);
    if (stopping_ && !opener_.joinable()) return;
    stopping_ = true;
  }
  cv_.notify_all();
  if (opener_.joinable()) opener_.join();
  if (timer_ != 0) {
    loop_.cancel_timer(timer_);
    timer_ = 0;
  }
  if (discovery_) {
    loop_.remove_fd(discovery_->fd());
    discovery_.reset();
  }
  devices_.clear();
  graveyard_.clear();
  to_start_.clear();
}

const PoolDevice* DevicePool::find(const std::string& id_or_serial) const {
  auto it = devices_.find(id_or_serial);
  if (it != devices_.end()) return &it->second;
  for (const auto& [serial, d] : devices_) {
    if (d.id == id_or_serial || d.spec == id_or_serial) return &d;
  }
  return nullptr;
}

void DevicePool::on_discovery_event(const drivers::DeviceEvent& ev) {
  switch (ev.kind) {
    case drivers::DeviceEventKind::kAttached:
      unidentified_.erase(ev.spec);
      if (!ev.device) return;
      {
        std::lock_guard lock(mutex_);
        to_start_.push_back(ev.device);
      }
      cv_.notify_one();
      return;
    case drivers::DeviceEventKind::kDetached:
      detach(ev.serial);
      return;
    case drivers::DeviceEventKind::kProbeFailed:
    case drivers::DeviceEventKind::kUnidentified:
      if (unidentified_[ev.spec] != ev.error) spdlog::info("discovery: {}", ev.error);
      unidentified_[ev.spec] = ev.error;
      return;
  }
}

std::vector<RefusedSpec> DevicePool::unrecognised() const {
  std::vector<RefusedSpec> out;
  for (const auto& [spec, reason] : unopened_) out.push_back({spec, reason});
  for (const auto& [spec, reason] : unidentified_) {
    // A port that went away is no longer news (a usb: spec has no node to look at).
    const std::string node = spec.starts_with("hid:") ? spec.substr(4) : spec;
    std::error_code ec;
    if (spec.starts_with("usb:") || std::filesystem::exists(node, ec)) out.push_back({spec, reason});
  }
  return out;
}

std::optional<std::string> DevicePool::stream_warning(const std::string& serial) const {
  auto it = health_.find(serial);
  return it == health_.end() ? std::nullopt : it->second.warning();
}

void DevicePool::bury(std::shared_ptr<drivers::Device> device) {
  {
    std::lock_guard lock(mutex_);
    graveyard_.push_back(std::move(device));
  }
  cv_.notify_one();
}

void DevicePool::opener_main() {
  for (;;) {
    std::vector<std::string> specs;
    std::deque<std::shared_ptr<drivers::Device>> discovered;
    std::vector<std::shared_ptr<drivers::Device>> dead;
    {
      std::unique_lock lock(mutex_);
      cv_.wait_for(lock, std::chrono::milliseconds(options_.reopen_ms),
                   [this] { return stopping_ || !to_start_.empty() || !graveyard_.empty(); });
      if (stopping_) break;
      dead.swap(graveyard_);
      discovered.swap(to_start_);
      for (const auto& spec : specs_) {
        if (open_specs_.insert(spec).second) specs.push_back(spec);
      }
    }
    dead.clear();  // device destructors (reader-thread joins) run here, off the loop
    const auto stream = [this](std::shared_ptr<Opened> o) {
      auto holder = std::make_shared<Holder>();
      holder->ring = std::make_unique<drivers::SampleRing>(options_.ring_capacity);
      holder->device = o->device;
      if (auto ok = o->device->start_stream(*holder->ring); !ok) {
        o->error = "start stream: " + ok.error().message;
        o->device.reset();
        return o;
      }
      o->ring = holder->ring.get();
      o->device = std::shared_ptr<drivers::Device>(holder, holder->device.get());
      return o;
    };
    for (const auto& spec : specs) {
      auto o = std::make_shared<Opened>();
      o->spec = spec;
      try {
        auto parsed = drivers::parse_device_spec(spec);
        auto dev = parsed ? drivers::open_device(*parsed)
                          : Result<std::unique_ptr<drivers::Device>>(std::unexpected(parsed.error()));
        if (!dev) {
          o->error = dev.error().message;
        } else {
          o->device = std::shared_ptr<drivers::Device>(std::move(*dev));
          o = stream(o);
        }
      } catch (const std::exception& e) {
        o->error = std::string("open: ") + e.what();
        o->device.reset();
      }
      loop_.post([this, o] { on_opened(o); });
    }
    for (auto& dev : discovered) {
      auto o = std::make_shared<Opened>();
      o->spec = "discovered";
      o->device = std::move(dev);
      try {
        o = stream(o);
      } catch (const std::exception& e) {
        o->error = std::string("start stream: ") + e.what();
        o->device.reset();
      }
      loop_.post([this, o] { on_opened(o); });
    }
  }
}

void DevicePool::on_opened(std::shared_ptr<Opened> o) {
  if (!o->device) {
    unopened_[o->spec] = o->error;
    std::lock_guard lock(mutex_);
    open_specs_.erase(o->spec);
    auto& last = last_error_[o->spec];
    if (last != o->error) {
      spdlog::warn("device {}: {} (retrying every {} ms)", o->spec, o->error, options_.reopen_ms);
      last = o->error;
    }
    return;
  }
  const auto& ident = o->device->identity();
  if (devices_.contains(ident.serial)) {
    spdlog::warn("device {}: serial {} is already attached; ignoring this one", o->spec, ident.serial);
    bury(std::move(o->device));
    return;
  }
  unopened_.erase(o->spec);
  {
    std::lock_guard lock(mutex_);
    last_error_.erase(o->spec);
  }
  PoolDevice d;
  d.serial = ident.serial;
  d.id = ident.serial;
  d.spec = o->spec;
  d.transport = o->spec;
  d.device = o->device;
  d.ring = o->ring;
  auto [it, inserted] = devices_.emplace(d.serial, std::move(d));
  spdlog::info("device {} ({} {} {}) attached from {}", it->second.serial, ident.vendor, ident.model, ident.firmware,
               it->second.spec);
  if (callbacks_.attached) callbacks_.attached(it->second);
}

void DevicePool::detach(const std::string& serial) {
  auto it = devices_.find(serial);
  if (it == devices_.end()) return;
  auto dev = std::move(it->second.device);
  const std::string spec = it->second.spec;
  devices_.erase(it);
  health_.erase(serial);
  {
    std::lock_guard lock(mutex_);
    open_specs_.erase(spec);
  }
  bury(std::move(dev));
  spdlog::info("device {} is gone", serial);
  if (callbacks_.detached) callbacks_.detached(serial);
}

void DevicePool::drain() {
  std::vector<std::string> gone;
  const double now_s = std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
  for (auto& [serial, d] : devices_) {
    if (d.device->gone()) {
      gone.push_back(serial);
      continue;
    }
    health_[serial].update(d.device->stats(), d.device->capabilities().rate_hz, now_s);
    for (;;) {
      const std::size_t n = d.ring->pop_bulk(std::span<drivers::Sample>(buffer_));
      if (n == 0) break;
      if (callbacks_.samples) callbacks_.samples(serial, std::span<const drivers::Sample>(buffer_.data(), n));
      if (n < buffer_.size()) break;
    }
  }
  for (const auto& s : gone) detach(s);
}

}  // namespace calib::pool
