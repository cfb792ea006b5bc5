// SPDX-License-Identifier: MIT
// The input shape of the stream-parser fuzz targets: the first byte says where to tear the
// rest in two, so that messages split across reads are covered.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <span>

namespace calib::fuzz {

// Feeds data[1..size) to `parser` in two pieces, split after data[0] bytes (at most all of
// them); `on_item` gets what each piece completes. Nothing is fed when the input is empty.
template <typename Parser, typename OnItem>
void feed_split_at_first_byte(const std::uint8_t* data, std::size_t size, Parser& parser, OnItem&& on_item) {
  if (size < 1) return;
  const std::span<const std::uint8_t> rest(data + 1, size - 1);
  const std::size_t split = std::min<std::size_t>(data[0], rest.size());
  parser.feed(rest.first(split), on_item);
  parser.feed(rest.subspan(split), on_item);
}

}  // namespace calib::fuzz
