// SPDX-License-Identifier: MIT
// Reading and writing golden .hex frame files (see calib/proto/golden.hpp). This is the one
// file of the proto folder that does I/O; it is a separate library (calib_proto_golden) so
// the codec itself stays pure.
#include "calib/proto/golden.hpp"

#include <fstream>
#include <sstream>

namespace calib::proto {
namespace {

int hex_value(char c) noexcept {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

}  // namespace

std::filesystem::path golden_dir() {
  return std::filesystem::path(CALIB_PROTO_EXAMPLES_DIR);
}

Result<std::vector<std::uint8_t>> parse_hex_text(std::string_view text) {
  std::vector<std::uint8_t> bytes;
  std::size_t line_no = 0;
  while (!text.empty()) {
    const std::size_t eol = text.find('\n');
    std::string_view line = text.substr(0, eol);
    text = eol == std::string_view::npos ? std::string_view{} : text.substr(eol + 1);
    ++line_no;
    if (!line.empty() && line.front() == '#') {
      continue;
    }
    int high = -1;
    for (char c : line) {
      if (c == ' ' || c == '\t' || c == '\r') {
        if (high >= 0) {
          return fail(ErrorCode::kInvalidArgument, "hex line " + std::to_string(line_no) + ": odd digit count");
        }
        continue;
      }
      const int v = hex_value(c);
      if (v < 0) {
        return fail(ErrorCode::kInvalidArgument, "hex line " + std::to_string(line_no) + ": bad character");
      }
      if (high < 0) {
        high = v;
      } else {
        bytes.push_back(static_cast<std::uint8_t>(high * 16 + v));
        high = -1;
      }
    }
    if (high >= 0) {
      return fail(ErrorCode::kInvalidArgument, "hex line " + std::to_string(line_no) + ": odd digit count");
    }
  }
  return bytes;
}

Result<std::vector<std::uint8_t>> load_hex_file(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    return fail(ErrorCode::kNotFound, "cannot open " + path.string());
  }
  std::ostringstream text;
  text << in.rdbuf();
  return parse_hex_text(text.str());
}

Result<std::vector<std::uint8_t>> load_golden(std::string_view name) {
  return load_hex_file(golden_dir() / (std::string(name) + ".hex"));
}

std::string format_hex_file(std::span<const std::string> comment_lines, std::span<const std::uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string out;
  for (const auto& line : comment_lines) {
    out += line.empty() ? "#" : "# " + line;
    out += '\n';
  }
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    out += kDigits[bytes[i] >> 4];
    out += kDigits[bytes[i] & 0x0F];
    out += (i % 16 == 15 || i + 1 == bytes.size()) ? '\n' : ' ';
  }
  return out;
}

}  // namespace calib::proto
