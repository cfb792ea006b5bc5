// SPDX-License-Identifier: MIT
// libFuzzer target: the MAVLink streaming frame parser and every message decoder. The input
// is fed in two pieces (split at its first byte) so frames torn across reads are covered;
// every delivered frame must carry a full-length payload and decode without crashing.
#include <cstdlib>
#include <span>

#include "mavlink/frame.hpp"
#include "mavlink/messages.hpp"
#include "split_feed.hpp"

namespace mav = calib::drivers::mavlink;

namespace {

void decode_all(const mav::Frame& f) {
  const auto info = mav::msg_info(f.msgid);
  if (!info || f.payload.size() != info->full_len) std::abort();  // the parser promises both
  (void)mav::decode_heartbeat(f);
  (void)mav::decode_param_request_read(f);
  (void)mav::decode_param_request_list(f);
  (void)mav::decode_param_set(f);
  (void)mav::decode_command_long(f);
  (void)mav::decode_command_ack(f);
  (void)mav::decode_scaled_imu(f);
  (void)mav::decode_raw_imu(f);
  (void)mav::decode_highres_imu(f);
  if (auto s = mav::decode_statustext(f); s && s->text.size() > 50) std::abort();
  if (auto p = mav::decode_param_value(f); p && p->param_id.size() > 16) std::abort();
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  mav::FrameParser parser;
  std::uint64_t delivered = 0;
  calib::fuzz::feed_split_at_first_byte(data, size, parser, [&](const mav::Frame& f) {
    ++delivered;
    decode_all(f);
  });
  if (parser.stats().frames != delivered) std::abort();
  return 0;
}
