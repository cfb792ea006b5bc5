// SPDX-License-Identifier: MIT
// The byte-stream transport every device family reads and writes through: serial ports
// (termios), any already-open fd (socketpairs in tests), USB bulk and HID (via
// packet_transport.hpp). One interface so the wire protocol runs unchanged over all of them.
//
// Contract: read() never blocks (0 bytes = nothing available now); write() blocks until all
// bytes are written or the deadline passes; native_handle() is an fd that becomes readable
// (POLLIN) when read() may return data or report the device gone. A device that vanishes
// (EIO/ENODEV/POLLHUP on a tty, EOF on a socket, LIBUSB_ERROR_NO_DEVICE, hid_read -1) is
// reported as ErrorCode::kDeviceGone, never by a crash or an exception.
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <string>

#include "calib/result.hpp"

namespace calib::drivers {

// Line parameters. Serial transports apply them (8N1 always); others accept and ignore them.
struct LineParams {
  std::uint32_t baud = 115200;
  bool rtscts = false;      // hardware flow control
  bool low_latency = true;  // ASYNC_LOW_LATENCY and FTDI latency_timer = 1 ms where available
};

class Transport {
 public:
  virtual ~Transport() = default;

  // Opens (or re-opens after close()) the underlying device.
  virtual Result<void> open() = 0;
  virtual void close() noexcept = 0;
  virtual bool is_open() const noexcept = 0;

  // Non-blocking read: bytes read, 0 when nothing is available, kDeviceGone when vanished.
  virtual Result<std::size_t> read(std::span<std::uint8_t> out) = 0;
  // Writes every byte or fails: kTimeout at the deadline, kDeviceGone when vanished.
  virtual Result<void> write(std::span<const std::uint8_t> bytes, int timeout_ms) = 0;
  virtual Result<void> set_line_params(const LineParams& params) = 0;

  // fd for poll(POLLIN); -1 when closed.
  virtual int native_handle() const noexcept = 0;
  // Human-readable name for logs ("serial:/dev/ttyACM0").
  virtual std::string description() const = 0;
};

// Serial port via termios: raw mode, 8N1, baud, optional RTS/CTS, low latency.
// Works on real ttys, pty slaves and symlinks to them.
std::unique_ptr<Transport> make_serial_transport(std::string path, LineParams params = {});

// Adopts an already-open fd (socketpair, pipe); takes ownership. open() after close() fails.
std::unique_ptr<Transport> make_fd_transport(int fd, std::string name);

// Waits until `transport` is readable, `wake_fd` is readable, or timeout_ms passes.
// Returns true when the transport is readable (or reports hang-up, which read() then turns
// into kDeviceGone), false on timeout or wake. wake_fd may be -1.
Result<bool> wait_readable(const Transport& transport, int wake_fd, int timeout_ms);

}  // namespace calib::drivers
