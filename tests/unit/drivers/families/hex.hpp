// SPDX-License-Identifier: MIT
// Test helper: hex dumps as written in docs/device-protocols ("FD 17 00 ..", "00×20").
#pragma once

#include <cstdint>
#include <sstream>
#include <string>
#include <vector>

namespace calib::drivers::test {

// "AB CD 00×3" → {0xAB, 0xCD, 0, 0, 0}. Separators: spaces and '|'.
inline std::vector<std::uint8_t> hex(const std::string& text) {
  std::vector<std::uint8_t> out;
  std::istringstream in(text);
  std::string tok;
  while (in >> tok) {
    if (tok == "|") continue;
    std::size_t times = 1;
    if (const auto x = tok.find("\xC3\x97"); x != std::string::npos) {  // UTF-8 '×'
      times = std::stoul(tok.substr(x + 2));
      tok = tok.substr(0, x);
    }
    const auto byte = static_cast<std::uint8_t>(std::stoul(tok, nullptr, 16));
    out.insert(out.end(), times, byte);
  }
  return out;
}

}  // namespace calib::drivers::test
