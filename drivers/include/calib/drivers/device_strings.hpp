// SPDX-License-Identifier: MIT
// Validation of the strings a device reports about itself (serial, vendor, model, firmware,
// names) at the driver boundary, before they reach the daemon's log, its store, its socket
// or an operator's terminal.
//
// Problem: a device (or a configuration) may send anything: terminal escapes (ESC[2J clears
// the screen, ESC]0;…BEL sets a window title), BEL, C0/C1 controls, a newline that splits a
// log line, invalid UTF-8, or a megabyte of text. Rule: a device string is printable UTF-8
// (no C0/C1 controls, DEL, Unicode line/paragraph separators or bidirectional overrides) of
// at most kMaxDeviceStringBytes bytes. Anything else is kept visible but harmless: each
// offending byte or code point becomes a \xNN / \u{NNNN} escape (a backslash becomes \\ only
// when the string needed escaping, so clean strings pass unchanged), the result is cut at a
// code point boundary to the bound, and a note names the field and what was done.
#pragma once

#include <cstddef>
#include <string>
#include <string_view>

#include "calib/drivers/device.hpp"

namespace calib::drivers {

inline constexpr std::size_t kMaxDeviceStringBytes = 64;

struct CleanString {
  std::string text;
  bool escaped = false;    // non-printable bytes or code points were replaced
  bool truncated = false;  // cut to the bound
};

CleanString clean_device_string(std::string_view raw, std::size_t max_bytes = kMaxDeviceStringBytes);

// Cleans every string field of `id` in place; returns a note for the operator ("model: 3
// non-printable bytes escaped; serial: truncated to 64 bytes"), empty when all were clean.
std::string clean_identity(Identity& id);

}  // namespace calib::drivers
