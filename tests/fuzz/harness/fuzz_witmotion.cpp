// SPDX-License-Identifier: MIT
// libFuzzer target: the WitMotion 11-byte packet parser (no length, no terminator) and the
// packet decoders. Every packet delivered must re-encode to a packet with a valid checksum
// that parses back to itself.
#include <cstdlib>
#include <span>

#include "witmotion/packets.hpp"

namespace wm = calib::drivers::witmotion;

namespace {

void on_packet(const wm::Packet& p) {
  (void)wm::decode_accel(p);
  (void)wm::accel_counts(p);
  (void)wm::decode_angle(p);
  (void)wm::decode_register_read(p);
  const auto bytes = wm::encode_packet(p);
  wm::PacketParser again;
  int seen = 0;
  again.feed(bytes, [&](const wm::Packet& q) {
    ++seen;
    if (q.type != p.type || q.words != p.words) std::abort();
  });
  if (seen != 1) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size < 1) return 0;
  const std::span<const std::uint8_t> rest(data + 1, size - 1);
  const std::size_t split = std::min<std::size_t>(data[0], rest.size());
  wm::PacketParser parser;
  parser.feed(rest.first(split), on_packet);
  parser.feed(rest.subspan(split), on_packet);
  return 0;
}
