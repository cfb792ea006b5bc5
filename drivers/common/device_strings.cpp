// SPDX-License-Identifier: MIT
// Device string validation (see device_strings.hpp).
#include "calib/drivers/device_strings.hpp"

#include <array>
#include <cstdint>
#include <cstdio>

#include "calib/utf8.hpp"

namespace calib::drivers {
namespace {

std::string hex_escape(unsigned char b) {
  std::array<char, 8> buf{};
  std::snprintf(buf.data(), buf.size(), "\\x%02X", b);
  return buf.data();
}

std::string code_point_escape(char32_t cp) {
  std::array<char, 16> buf{};
  std::snprintf(buf.data(), buf.size(), "\\u{%04X}", static_cast<unsigned>(cp));
  return buf.data();
}

bool clean(std::string_view s) {
  for (std::size_t i = 0; i < s.size();) {
    char32_t cp = 0;
    const std::size_t n = utf8::sequence_at(s, i, cp);
    if (n == 0 || !utf8::terminal_inert(cp)) return false;
    i += n;
  }
  return true;
}

}  // namespace

CleanString clean_device_string(std::string_view raw, std::size_t max_bytes) {
  CleanString out;
  if (clean(raw)) {
    out.text = std::string(raw);
  } else {
    out.escaped = true;
    for (std::size_t i = 0; i < raw.size();) {
      char32_t cp = 0;
      const std::size_t n = utf8::sequence_at(raw, i, cp);
      if (n == 0) {
        out.text += hex_escape(static_cast<unsigned char>(raw[i]));
        i += 1;
        continue;
      }
      if (cp == '\\') {
        out.text += "\\\\";
      } else if (!utf8::terminal_inert(cp)) {
        out.text += cp < 0x80 ? hex_escape(static_cast<unsigned char>(cp)) : code_point_escape(cp);
      } else {
        out.text.append(raw.substr(i, n));
      }
      i += n;
    }
  }
  if (out.text.size() > max_bytes) {
    std::size_t cut = max_bytes;
    while (cut > 0 && (static_cast<unsigned char>(out.text[cut]) & 0xC0) == 0x80) --cut;  // code point boundary
    out.text.resize(cut);
    out.truncated = true;
  }
  return out;
}

std::string clean_identity(Identity& id) {
  std::string note;
  const std::array<std::pair<const char*, std::string*>, 5> fields{{{"family", &id.family},
                                                                    {"vendor", &id.vendor},
                                                                    {"model", &id.model},
                                                                    {"serial", &id.serial},
                                                                    {"firmware", &id.firmware}}};
  for (const auto& [name, value] : fields) {
    CleanString c = clean_device_string(*value);
    if (!c.escaped && !c.truncated) continue;
    if (!note.empty()) note += "; ";
    note += std::string(name) + ":";
    if (c.escaped) note += " non-printable or invalid UTF-8 bytes escaped";
    if (c.truncated) {
      note +=
          std::string(c.escaped ? " and" : "") + " truncated to " + std::to_string(kMaxDeviceStringBytes) + " bytes";
    }
    *value = std::move(c.text);
  }
  return note;
}

}  // namespace calib::drivers
