// SPDX-License-Identifier: MIT
// Golden frames: loading and writing the frozen example frames in proto/wire/examples/.
// File format: lines starting with '#' are comments; every other line holds hex byte pairs
// separated by whitespace. The bytes are one complete encoded frame (COBS, ending in 0x00).
// Used by the tests of both sides (host codec, mock device) and by the generator program.
#pragma once

#include <cstdint>
#include <filesystem>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "calib/result.hpp"

namespace calib::proto {

// proto/wire/examples in the source tree this library was built from.
std::filesystem::path golden_dir();

// Parses the text of a .hex file. Fails on a non-hex character or an odd digit count.
Result<std::vector<std::uint8_t>> parse_hex_text(std::string_view text);

// Reads and parses a .hex file.
Result<std::vector<std::uint8_t>> load_hex_file(const std::filesystem::path& path);

// Loads golden_dir()/<name>.hex, e.g. load_golden("info").
Result<std::vector<std::uint8_t>> load_golden(std::string_view name);

// Formats a .hex file: each comment line prefixed with "# ", then 16 bytes per line.
std::string format_hex_file(std::span<const std::string> comment_lines, std::span<const std::uint8_t> bytes);

}  // namespace calib::proto
