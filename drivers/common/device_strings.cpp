// SPDX-License-Identifier: MIT
// Device string validation (see device_strings.hpp).
#include "calib/drivers/device_strings.hpp"

#include <array>
#include <cstdint>
#include <cstdio>

namespace calib::drivers {
namespace {

// Length of the valid UTF-8 sequence at s[i] and its code point, or 0 when invalid
// (overlong forms, surrogates and code points beyond U+10FFFF are invalid).
std::size_t utf8_sequence(std::string_view s, std::size_t i, char32_t& cp) {
  const auto b0 = static_cast<unsigned char>(s[i]);
  std::size_t n = 0;
  char32_t min = 0;
  if (b0 < 0x80) {
    cp = b0;
    return 1;
  }
  if ((b0 & 0xE0) == 0xC0) {
    n = 2, cp = b0 & 0x1F, min = 0x80;
  } else if ((b0 & 0xF0) == 0xE0) {
    n = 3, cp = b0 & 0x0F, min = 0x800;
  } else if ((b0 & 0xF8) == 0xF0) {
    n = 4, cp = b0 & 0x07, min = 0x10000;
  } else {
    return 0;
  }
  if (i + n > s.size()) return 0;
  for (std::size_t k = 1; k < n; ++k) {
    const auto b = static_cast<unsigned char>(s[i + k]);
    if ((b & 0xC0) != 0x80) return 0;
    cp = (cp << 6) | (b & 0x3F);
  }
  if (cp < min || cp > 0x10FFFF || (cp >= 0xD800 && cp <= 0xDFFF)) return 0;
  return n;
}

bool printable(char32_t cp) {
  if (cp < 0x20 || cp == 0x7F) return false;                                           // C0 controls, DEL
  if (cp >= 0x80 && cp <= 0x9F) return false;                                          // C1 controls (CSI, OSC, ...)
  if (cp == 0x2028 || cp == 0x2029) return false;                                      // line / paragraph separator
  if ((cp >= 0x202A && cp <= 0x202E) || (cp >= 0x2066 && cp <= 0x2069)) return false;  // bidi
  return true;
}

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
    const std::size_t n = utf8_sequence(s, i, cp);
    if (n == 0 || !printable(cp)) return false;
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
      const std::size_t n = utf8_sequence(raw, i, cp);
      if (n == 0) {
        out.text += hex_escape(static_cast<unsigned char>(raw[i]));
        i += 1;
        continue;
      }
      if (cp == '\\') {
        out.text += "\\\\";
      } else if (!printable(cp)) {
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
