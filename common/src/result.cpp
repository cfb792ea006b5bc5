// SPDX-License-Identifier: MIT
// Names of the error codes, as they appear in logs and on the control socket.
#include "calib/result.hpp"

namespace calib {

std::string_view error_code_name(ErrorCode code) noexcept {
  switch (code) {
    case ErrorCode::kOk:
      return "ok";
    case ErrorCode::kInvalidArgument:
      return "invalid_argument";
    case ErrorCode::kIo:
      return "io";
    case ErrorCode::kTimeout:
      return "timeout";
    case ErrorCode::kDeviceGone:
      return "device_gone";
    case ErrorCode::kProtocol:
      return "protocol";
    case ErrorCode::kNak:
      return "nak";
    case ErrorCode::kCorrupt:
      return "corrupt";
    case ErrorCode::kNotFound:
      return "not_found";
    case ErrorCode::kUnsupported:
      return "unsupported";
    case ErrorCode::kBusy:
      return "busy";
    case ErrorCode::kNumerical:
      return "numerical";
    case ErrorCode::kInsufficientData:
      return "insufficient_data";
    case ErrorCode::kPermission:
      return "permission";
    case ErrorCode::kState:
      return "state";
    case ErrorCode::kVerifyFailed:
      return "verify_failed";
    case ErrorCode::kInternal:
      return "internal";
  }
  return "unknown";
}

}  // namespace calib
