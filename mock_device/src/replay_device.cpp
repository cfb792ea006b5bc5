// SPDX-License-Identifier: MIT
// Replay of recorded traffic on a pty (see replay_device.hpp).
#include "replay_device.hpp"

#include <climits>

namespace calib::mock {

ReplayDevice::ReplayDevice(TrafficLog log, std::unique_ptr<PtyEndpoint> pty, std::int64_t now_ns)
    : log_(std::move(log)), pty_(std::move(pty)), sync_ns_(now_ns) {}

void ReplayDevice::on_readable(std::int64_t now_ns) {
  std::array<std::uint8_t, 4096> buf{};
  for (;;) {
    const std::size_t n = pty_->read_some(buf);
    if (n == 0) break;
    host_bytes_seen_ += n;
  }
  advance(now_ns);
}

void ReplayDevice::advance(std::int64_t now_ns) {
  while (next_ < log_.chunks.size()) {
    const TrafficChunk& c = log_.chunks[next_];
    if (c.dir == Direction::kHostToDevice) {
      if (host_bytes_seen_ < host_bytes_recorded_ + c.bytes.size()) return;  // wait for the host
      host_bytes_recorded_ += c.bytes.size();
      // Later device chunks keep their recorded delay after this host chunk.
      sync_ns_ = now_ns;
      sync_t_us_ = c.t_us;
      ++next_;
      continue;
    }
    const std::int64_t due_ns = sync_ns_ + static_cast<std::int64_t>(c.t_us - sync_t_us_) * 1000;
    if (now_ns < due_ns) return;
    pending_.insert(pending_.end(), c.bytes.begin(), c.bytes.end());
    ++next_;
  }
}

void ReplayDevice::pump(std::int64_t now_ns) {
  advance(now_ns);
  if (pending_.empty()) return;
  const std::size_t n = pty_->write_some(pending_);
  bytes_sent_ += n;
  pending_.erase(pending_.begin(), pending_.begin() + static_cast<std::ptrdiff_t>(n));
}

std::int64_t ReplayDevice::next_deadline_ns() const {
  if (next_ >= log_.chunks.size()) return INT64_MAX;
  const TrafficChunk& c = log_.chunks[next_];
  if (c.dir == Direction::kHostToDevice) return INT64_MAX;  // woken by host bytes
  return sync_ns_ + static_cast<std::int64_t>(c.t_us - sync_t_us_) * 1000;
}

}  // namespace calib::mock
