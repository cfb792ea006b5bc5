// SPDX-License-Identifier: MIT
// The daemon's devices: opens the --device specs (and, unless disabled, discovered ones),
// keeps each streaming into its own SPSC ring, drains the rings on the event loop and
// reports arrivals, departures and samples.
//
// Problem: devices are opened, probed and started with blocking requests, vanish at any
// time (unplug, a mock killed, a pty removed) and come back at the same or another path.
// Blocking work runs on the pool's own opener thread, never on the event loop; a device
// that reports gone() is detached at the next drain and its spec is retried every
// reopen_ms, so the same serial re-attaches by itself. A ring and its device are released
// together (device first, so the reader thread stops before its ring goes away), and the
// last reference is dropped on the opener thread because a driver's destructor may block.
// A spec that can never open as written (it does not parse, names an unknown family or
// option, gives a bad value, or breaks its family's rules: a text: spec without serial=) is
// refused at start with the reason — logged once, listed by refused(), never retried. A spec
// whose port is missing or silent may work later and is retried; until it opens,
// unrecognised() lists it with the last reason (e.g. the text-stream parser's "no parsable
// sample line …" with its units hint), so the operator sees it beside the devices; it also
// lists the discovered ports no family recognised (or whose open failed) while their node
// exists.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "calib/drivers/device.hpp"
#include "calib/drivers/discovery.hpp"
#include "calib/drivers/stream_health.hpp"
#include "calib/runtime/event_loop.hpp"

namespace calib::pool {

struct PoolDevice {
  std::string id;  // stable id used by io.calibd (= the serial)
  std::string serial;
  std::string spec;                         // what it was opened from
  std::string transport;                    // for ListDevices
  std::shared_ptr<drivers::Device> device;  // owns its ring (aliasing holder)
  drivers::SampleRing* ring = nullptr;
};

struct RefusedSpec {
  std::string spec;
  std::string reason;
};

struct DevicePoolOptions {
  std::vector<std::string> specs;
  bool discover = true;
  std::vector<drivers::WatchDir> discover_dirs;  // empty: the default device directories
  std::size_t ring_capacity = 1 << 14;
  int poll_ms = 10;
  int reopen_ms = 500;
};

struct DevicePoolCallbacks {
  std::function<void(const PoolDevice&)> attached;
  std::function<void(const std::string& serial)> detached;
  std::function<void(const std::string& serial, std::span<const drivers::Sample>)> samples;
};

class DevicePool {
 public:
  DevicePool(runtime::EventLoop& loop, DevicePoolOptions options, DevicePoolCallbacks callbacks);
  ~DevicePool();
  DevicePool(const DevicePool&) = delete;
  DevicePool& operator=(const DevicePool&) = delete;

  // Checks the specs (refusing those that can never open), starts the opener thread,
  // discovery and the drain timer.
  Result<void> start();
  void stop();

  const std::map<std::string, PoolDevice>& devices() const noexcept { return devices_; }
  const PoolDevice* find(const std::string& id_or_serial) const;
  const std::vector<RefusedSpec>& refused() const noexcept { return refused_; }
  // Loop thread: the specs tried and not open, with the last open error, and the discovered
  // ports present and not identified.
  std::vector<RefusedSpec> unrecognised() const;
  // Loop thread: "samples are going elsewhere: …" while the device's stream says so
  // (drivers::StreamHealth, judged at each drain).
  std::optional<std::string> stream_warning(const std::string& serial) const;

 private:
  struct Opened {
    std::string spec;
    std::shared_ptr<drivers::Device> device;
    drivers::SampleRing* ring = nullptr;  // owned by the holder behind `device`
    std::string error;
  };

  void opener_main();
  void drain();
  void on_opened(std::shared_ptr<Opened> opened);
  void detach(const std::string& serial);
  void on_discovery_event(const drivers::DeviceEvent& ev);
  void bury(std::shared_ptr<drivers::Device> device);

  runtime::EventLoop& loop_;
  DevicePoolOptions options_;
  DevicePoolCallbacks callbacks_;
  std::vector<std::string> specs_;                       // the specs that may open (fixed by start())
  std::vector<RefusedSpec> refused_;                     // the others, with their reasons
  std::map<std::string, PoolDevice> devices_;            // serial → device (loop thread)
  std::map<std::string, std::string> unopened_;          // spec → last open error (loop thread)
  std::map<std::string, std::string> unidentified_;      // discovered port → why it is not a device (loop thread)
  std::map<std::string, drivers::StreamHealth> health_;  // serial → its stream's health (loop thread)
  std::vector<drivers::Sample> buffer_;
  runtime::TimerId timer_ = 0;
  std::unique_ptr<drivers::DeviceDiscovery> discovery_;

  // Shared with the opener thread.
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stopping_ = false;
  std::set<std::string> open_specs_;                       // specs currently attached or being attached
  std::deque<std::shared_ptr<drivers::Device>> to_start_;  // discovered, not yet streaming
  std::vector<std::shared_ptr<drivers::Device>> graveyard_;
  std::map<std::string, std::string> last_error_;  // spec → last open error (log once)
  std::thread opener_;
};

}  // namespace calib::pool
