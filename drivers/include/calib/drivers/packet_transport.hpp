// SPDX-License-Identifier: MIT
// Adapts packet-oriented links (USB bulk endpoints, HID reports) to the byte-stream
// Transport. A pump thread waits on the link and appends received stream bytes to a
// bounded buffer; an eventfd (the native handle) is readable while bytes are buffered or
// the link is gone, so the device's reader thread polls USB and HID like a serial port.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "calib/drivers/transport.hpp"

namespace calib::drivers {

class PacketLink {
 public:
  virtual ~PacketLink() = default;
  virtual Result<void> open() = 0;
  virtual void close() noexcept = 0;
  // Waits up to timeout_ms for inbound stream bytes and copies them into `out`.
  // 0 on timeout; kDeviceGone once the device vanished. Called from one thread only.
  virtual Result<std::size_t> receive(std::span<std::uint8_t> out, int timeout_ms) = 0;
  // Sends stream bytes (packetised as the link requires) before the deadline.
  virtual Result<void> send(std::span<const std::uint8_t> bytes, int timeout_ms) = 0;
  virtual std::string description() const = 0;
};

inline constexpr std::size_t kPacketBufferBytes = 1 << 20;  // ~1 s of 16 devices' traffic

// The returned transport owns the link; open() opens it and starts the pump thread.
std::unique_ptr<Transport> make_packet_transport(std::unique_ptr<PacketLink> link,
                                                 std::size_t buffer_bytes = kPacketBufferBytes);

}  // namespace calib::drivers
