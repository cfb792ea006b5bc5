// SPDX-License-Identifier: MIT
// Shared fd plumbing for the fd-backed transports (serial, adopted fds): non-blocking
// read/write with deadline and the mapping from errno/poll flags to error values.
// Survives: EINTR, EAGAIN, partial writes, EIO/ENODEV/ENXIO after unplug or pty close,
// EOF on sockets and pipes.
#pragma once

#include <cstddef>
#include <cstdint>
#include <span>
#include <string>

#include "calib/result.hpp"

namespace calib::drivers::detail {

// True when errno means the device is gone rather than a transient failure.
bool errno_means_gone(int err) noexcept;

// One non-blocking read. `eof_is_gone`: a 0-byte read means EOF (sockets/pipes) rather
// than "no data" (ttys in raw mode with VMIN=0 return 0 when empty).
Result<std::size_t> fd_read(int fd, std::span<std::uint8_t> out, bool eof_is_gone, const std::string& name);

// Writes all of `bytes`, polling for POLLOUT until timeout_ms passes.
Result<void> fd_write_all(int fd, std::span<const std::uint8_t> bytes, int timeout_ms, const std::string& name);

std::string errno_text(const char* what, int err);

}  // namespace calib::drivers::detail
