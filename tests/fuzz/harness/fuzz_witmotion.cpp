// SPDX-License-Identifier: MIT
// libFuzzer target: the WitMotion 11-byte packet parser (no length, no terminator) and the
// packet decoders. Every packet delivered must re-encode to a packet with a valid checksum
// that parses back to itself.
#include <cstdlib>
#include <span>

#include "split_feed.hpp"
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
  wm::PacketParser parser;
  calib::fuzz::feed_split_at_first_byte(data, size, parser, on_packet);
  return 0;
}
