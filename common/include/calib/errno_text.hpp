// SPDX-License-Identifier: MIT
// The text of an errno value, safe to call from any thread (std::strerror may reuse one
// static buffer; glibc's strerrordesc_np returns constant strings).
#pragma once

#include <string.h>  // strerrordesc_np (GNU)

#include <string>

namespace calib {

inline std::string errno_message(int err) {
  const char* text = ::strerrordesc_np(err);
  return text != nullptr ? std::string(text) : "error " + std::to_string(err);
}

}  // namespace calib
