// SPDX-License-Identifier: MIT
// Error values shared by every module: a stable code plus a human-readable message.
// Module boundaries return Result<T> (std::expected); exceptions never cross them.
#pragma once

#include <cstdint>
#include <expected>
#include <string>
#include <string_view>

namespace calib {

// Append-only: these codes cross the control socket (proto/control) and the store.
enum class ErrorCode : std::uint16_t {
  kOk = 0,
  kInvalidArgument = 1,    // a caller passed something malformed
  kIo = 2,                 // an OS call failed (errno in the message)
  kTimeout = 3,            // a deadline passed
  kDeviceGone = 4,         // the device vanished (unplugged, pty closed)
  kProtocol = 5,           // the peer broke the wire protocol
  kNak = 6,                // the device refused a request (its code in the message)
  kCorrupt = 7,            // CRC or structural check failed
  kNotFound = 8,           // no such device, session, file or record
  kUnsupported = 9,        // the device or build cannot do this
  kBusy = 10,              // the resource is held by someone else
  kNumerical = 11,         // a solve failed or produced non-finite values
  kInsufficientData = 12,  // too few poses or samples for what was asked
  kPermission = 13,        // the caller may not do this (admin operation)
  kState = 14,             // not allowed in the current state
  kVerifyFailed = 15,      // a read-back or verification did not match
  kInternal = 16,          // a bug: an invariant did not hold
};

std::string_view error_code_name(ErrorCode code) noexcept;

struct Error {
  ErrorCode code = ErrorCode::kInternal;
  std::string message;
};

template <typename T>
using Result = std::expected<T, Error>;

// Shorthand for returning an error: `return fail(ErrorCode::kIo, "open: ...");`
inline std::unexpected<Error> fail(ErrorCode code, std::string message) {
  return std::unexpected<Error>(Error{code, std::move(message)});
}

}  // namespace calib
