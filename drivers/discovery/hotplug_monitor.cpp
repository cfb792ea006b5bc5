// SPDX-License-Identifier: MIT
// Hotplug monitor (see discovery.hpp). Problem: arrival/departure notifications are lossy
// and racy — a node can appear between the initial scan and the start of the watch, inotify
// can overflow, a directory (/dev/serial/by-id) may not exist until the first USB serial
// device arrives, and libusb hotplug is not available everywhere. The monitor therefore
// subscribes first (inotify watches, libusb hotplug callback) and only then scans, and it
// treats every notification as "rescan now": the event list is always the difference between
// two complete scans, so duplicates and missed notifications cannot corrupt it. A periodic
// rescan (rescan_interval_ms) covers directories created later, overflowed queues and USB
// without hotplug support.
#include <libusb-1.0/libusb.h>
#include <poll.h>
#include <sys/eventfd.h>
#include <sys/inotify.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <map>
#include <mutex>
#include <thread>

#include "calib/drivers/discovery.hpp"
#include "discovery/port_scan.hpp"

namespace calib::drivers {
namespace {

class Monitor final : public HotplugMonitor {
 public:
  explicit Monitor(HotplugOptions options) : options_(std::move(options)) {
    if (options_.dirs.empty()) options_.dirs = detail::default_watch_dirs(options_.roots);
  }

  ~Monitor() override {
    stop_.store(true);
    signal(wake_fd_);
    if (thread_.joinable()) thread_.join();
    if (usb_ctx_ != nullptr) {
      if (usb_hotplug_) libusb_hotplug_deregister_callback(usb_ctx_, usb_handle_);
      libusb_exit(usb_ctx_);
    }
    for (int fd : {inotify_fd_, wake_fd_, event_fd_}) {
      if (fd >= 0) ::close(fd);
    }
  }

  Result<void> start() {
    event_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    wake_fd_ = ::eventfd(0, EFD_CLOEXEC | EFD_NONBLOCK);
    inotify_fd_ = ::inotify_init1(IN_CLOEXEC | IN_NONBLOCK);
    if (event_fd_ < 0 || wake_fd_ < 0 || inotify_fd_ < 0)
      return fail(ErrorCode::kIo, "hotplug: eventfd/inotify failed");
    add_watches();  // subscribe ...
    if (options_.usb) start_usb();
    rescan();  // ... then enumerate
    thread_ = std::thread([this] { run(); });
    return {};
  }

  int fd() const noexcept override { return event_fd_; }

  std::vector<LocationEvent> drain() override {
    std::lock_guard lock(mutex_);
    std::uint64_t v = 0;
    [[maybe_unused]] auto r = ::read(event_fd_, &v, sizeof v);
    std::vector<LocationEvent> out;
    out.swap(pending_);
    return out;
  }

  void forget(const std::string& location) override {
    {
      std::lock_guard lock(mutex_);
      known_.erase(location);
    }
    signal(wake_fd_);  // rescan soon
  }

  std::string usb_mode() const override {
    if (!options_.usb) return "off";
    return usb_hotplug_ ? "libusb-hotplug" : "periodic-scan";
  }

 private:
  static void signal(int fd) noexcept {
    if (fd < 0) return;
    const std::uint64_t one = 1;
    [[maybe_unused]] auto w = ::write(fd, &one, sizeof one);
  }

  static constexpr std::uint32_t kWatchMask =
      IN_CREATE | IN_DELETE | IN_MOVED_FROM | IN_MOVED_TO | IN_ATTRIB | IN_DELETE_SELF | IN_MOVE_SELF;

  void add_watches() {
    wds_.clear();
    for (const auto& w : options_.dirs) wds_.push_back(::inotify_add_watch(inotify_fd_, w.dir.c_str(), kWatchMask));
  }

  // Drains inotify; a watch the kernel dropped (directory removed: IN_IGNORED) is marked so
  // add_missing_watches() re-adds it once the directory exists again.
  void drain_inotify() {
    alignas(inotify_event) char buf[8192];
    ssize_t n = 0;
    while ((n = ::read(inotify_fd_, buf, sizeof buf)) > 0) {
      for (ssize_t off = 0; off + static_cast<ssize_t>(sizeof(inotify_event)) <= n;) {
        const auto* ev = reinterpret_cast<const inotify_event*>(buf + off);
        if ((ev->mask & IN_IGNORED) != 0) {
          for (int& wd : wds_) {
            if (wd == ev->wd) wd = -1;
          }
        }
        off += static_cast<ssize_t>(sizeof(inotify_event) + ev->len);
      }
    }
  }

  void start_usb() {
    if (libusb_init(&usb_ctx_) != 0) {
      usb_ctx_ = nullptr;
      return;
    }
    if (libusb_has_capability(LIBUSB_CAP_HAS_HOTPLUG) == 0) return;
    const int vid = options_.usb_vendor_id != 0 ? options_.usb_vendor_id : LIBUSB_HOTPLUG_MATCH_ANY;
    const int pid = options_.usb_product_id != 0 ? options_.usb_product_id : LIBUSB_HOTPLUG_MATCH_ANY;
    const int r = libusb_hotplug_register_callback(
        usb_ctx_,
        static_cast<libusb_hotplug_event>(LIBUSB_HOTPLUG_EVENT_DEVICE_ARRIVED | LIBUSB_HOTPLUG_EVENT_DEVICE_LEFT),
        LIBUSB_HOTPLUG_NO_FLAGS, vid, pid, LIBUSB_HOTPLUG_MATCH_ANY, &Monitor::on_usb_hotplug, this, &usb_handle_);
    usb_hotplug_ = r == LIBUSB_SUCCESS;
  }

  static int LIBUSB_CALL on_usb_hotplug(libusb_context*, libusb_device*, libusb_hotplug_event, void* self) {
    static_cast<Monitor*>(self)->usb_dirty_ = true;  // enumerate outside the callback
    return 0;
  }

  std::map<std::string, PortCandidate> scan() const {
    std::vector<std::vector<PortCandidate>> lists;
    for (const auto& w : options_.dirs) lists.push_back(detail::scan_watch_dir(w, options_.roots));
    if (options_.usb) lists.push_back(enumerate_usb_candidates(options_.usb_vendor_id, options_.usb_product_id));
    std::map<std::string, PortCandidate> out;
    for (auto& c : detail::merge_by_location(lists)) out.emplace(c.location, std::move(c));
    return out;
  }

  void rescan() {
    auto now = scan();
    std::lock_guard lock(mutex_);
    bool any = false;
    for (const auto& [loc, c] : known_) {
      if (!now.contains(loc)) {
        pending_.push_back({LocationEventKind::kDeparted, c});
        any = true;
      }
    }
    for (const auto& [loc, c] : now) {
      if (!known_.contains(loc)) {
        pending_.push_back({LocationEventKind::kArrived, c});
        any = true;
      }
    }
    known_ = std::move(now);
    if (any) signal(event_fd_);
  }

  void run() noexcept {
    try {
      loop();
    } catch (...) {
      // A scan threw (filesystem error): stop watching rather than crash; fd() stays valid.
    }
  }

  void loop() {
    std::vector<pollfd> fds;
    while (!stop_.load()) {
      fds.assign({{inotify_fd_, POLLIN, 0}, {wake_fd_, POLLIN, 0}});
      const libusb_pollfd** usb_fds = usb_hotplug_ ? libusb_get_pollfds(usb_ctx_) : nullptr;
      for (int i = 0; usb_fds != nullptr && usb_fds[i] != nullptr; ++i) {
        fds.push_back({usb_fds[i]->fd, usb_fds[i]->events, 0});
      }
      if (usb_fds != nullptr) libusb_free_pollfds(usb_fds);
      const int r = ::poll(fds.data(), fds.size(), options_.rescan_interval_ms);
      if (r < 0 && errno != EINTR) return;
      if (stop_.load()) return;
      bool dirty = r == 0;  // periodic rescan
      if ((fds[0].revents & POLLIN) != 0) {
        drain_inotify();
        dirty = true;
      }
      if ((fds[1].revents & POLLIN) != 0) {
        std::uint64_t v = 0;
        [[maybe_unused]] auto rr = ::read(wake_fd_, &v, sizeof v);
        dirty = true;
      }
      if (usb_hotplug_) {
        timeval zero{0, 0};
        libusb_handle_events_timeout_completed(usb_ctx_, &zero, nullptr);
        if (usb_dirty_.exchange(false)) dirty = true;
      }
      add_missing_watches();
      if (dirty) rescan();
    }
  }

  // A watched directory that did not exist (by-id before the first USB serial device).
  void add_missing_watches() {
    for (std::size_t i = 0; i < options_.dirs.size(); ++i) {
      if (wds_[i] < 0) wds_[i] = ::inotify_add_watch(inotify_fd_, options_.dirs[i].dir.c_str(), kWatchMask);
    }
  }

  HotplugOptions options_;
  int event_fd_ = -1;
  int wake_fd_ = -1;
  int inotify_fd_ = -1;
  std::vector<int> wds_;  // inotify watch per options_.dirs entry, -1 when not watched
  libusb_context* usb_ctx_ = nullptr;
  libusb_hotplug_callback_handle usb_handle_{};
  bool usb_hotplug_ = false;
  std::atomic<bool> usb_dirty_{false};
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::mutex mutex_;
  std::map<std::string, PortCandidate> known_;
  std::vector<LocationEvent> pending_;
};

}  // namespace

Result<std::unique_ptr<HotplugMonitor>> HotplugMonitor::create(HotplugOptions options) {
  auto m = std::make_unique<Monitor>(std::move(options));
  if (auto r = m->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<HotplugMonitor>(std::move(m));
}

}  // namespace calib::drivers
