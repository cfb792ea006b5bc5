// SPDX-License-Identifier: MIT
// Replays recorded traffic (traffic_log.hpp) as a device on a pty.
//
// Device→host chunks are released in order; each waits until the host has sent at least
// as many bytes as had been recorded from the host before it (so replies never overtake
// their requests, however slowly the new host talks), and then for the same delay after
// that point as in the recording. Host bytes are counted, not compared: a replay shows
// how a host copes with the recorded device stream, it does not judge the host.
#pragma once

#include <cstdint>
#include <memory>

#include "pty_endpoint.hpp"
#include "traffic_log.hpp"

namespace calib::mock {

class ReplayDevice {
 public:
  ReplayDevice(TrafficLog log, std::unique_ptr<PtyEndpoint> pty, std::int64_t now_ns);
  int fd() const noexcept { return pty_->fd(); }
  void on_readable(std::int64_t now_ns);
  void pump(std::int64_t now_ns);
  std::int64_t next_deadline_ns() const;  // next recorded chunk due (pending output: POLLOUT)
  bool has_pending_output() const noexcept { return !pending_.empty(); }
  std::uint64_t bytes_sent() const noexcept { return bytes_sent_; }

 private:
  void advance(std::int64_t now_ns);  // releases due chunks into pending_

  TrafficLog log_;
  std::unique_ptr<PtyEndpoint> pty_;
  std::size_t next_ = 0;                   // next chunk to consider
  std::uint64_t host_bytes_seen_ = 0;      // from the new host
  std::uint64_t host_bytes_recorded_ = 0;  // h2d bytes in chunks before next_
  std::uint64_t sync_t_us_ = 0;            // recorded time of the last h2d chunk passed
  std::int64_t sync_ns_;                   // when that sync point was reached live
  std::vector<std::uint8_t> pending_;
  std::uint64_t bytes_sent_ = 0;
};

}  // namespace calib::mock
