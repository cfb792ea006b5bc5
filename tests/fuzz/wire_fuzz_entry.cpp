// SPDX-License-Identifier: MIT
// Fuzz entry for the wire codec (see wire_fuzz_entry.hpp). Every accepted frame's payload
// goes to the parser its type names; any accepted payload must be canonical (re-encode to
// the same bytes) and the frame must survive encode → decode unchanged.
#include "wire_fuzz_entry.hpp"

#include <algorithm>
#include <span>
#include <vector>

#include "calib/proto/hid_report.hpp"
#include "calib/proto/wire.hpp"

namespace calib::proto::fuzz {
namespace {

bool same(const PayloadBuffer& buf, std::size_t n, std::span<const std::uint8_t> p) {
  return n == p.size() && std::equal(p.begin(), p.end(), buf.begin());
}

// Parses `p` as `type`. Returns 1 if accepted, 0 if rejected; counts canonical violations.
std::size_t check_payload(MsgType type, std::span<const std::uint8_t> p, FuzzOutcome& out) {
  PayloadBuffer buf{};
  bool ok = false;
  bool canonical = true;
  switch (type) {
    case MsgType::kInfo:
      if (auto v = parse_info(p)) ok = true, canonical = same(buf, encode_info(*v, buf), p);
      break;
    case MsgType::kSamples: {
      SampleBatch b;
      if (parse_samples(p, b)) {
        ok = true;
        auto n = encode_samples(b, buf);
        canonical = n && same(buf, *n, p);
      }
      break;
    }
    case MsgType::kCalStage:
      if (auto v = parse_cal_record(p)) ok = true, canonical = same(buf, encode_cal_record(*v, buf), p);
      break;
    case MsgType::kCalInfo:
      if (auto v = parse_cal_info(p)) ok = true, canonical = same(buf, encode_cal_info(*v, buf), p);
      break;
    case MsgType::kSetRate:
    case MsgType::kCalCommit:
    case MsgType::kCalConfirm:
      if (auto v = parse_u32(p)) ok = true, canonical = same(buf, encode_u32(*v, buf), p);
      break;
    case MsgType::kSetOutputMode:
      if (auto v = parse_output_mode(p)) ok = true, canonical = same(buf, encode_output_mode(*v, buf), p);
      break;
    case MsgType::kAck:
      if (auto v = parse_ack(p)) ok = true, canonical = same(buf, encode_ack(*v, buf), p);
      break;
    case MsgType::kNak:
      if (auto v = parse_nak(p)) ok = true, canonical = same(buf, encode_nak(*v, buf), p);
      break;
    default:
      ok = p.empty();  // requests without payload
      break;
  }
  if (ok && !canonical) ++out.violations;
  if (ok) ++out.parsed;
  return ok ? 1 : 0;
}

void on_frame(const FrameView& f, FuzzOutcome& out) {
  ++out.frames;
  (void)msg_type_name(f.header.type);
  check_payload(f.header.type, f.payload, out);
  // Round trip of the frame itself.
  EncodedFrame enc{};
  auto n = encode_frame(f.header.type, f.header.seq, f.payload, enc);
  if (!n) {
    ++out.violations;
    return;
  }
  const std::vector<std::uint8_t> payload(f.payload.begin(), f.payload.end());
  const FrameHeader header = f.header;
  FrameDecoder again;
  std::size_t seen = 0;
  again.feed(std::span(enc).first(*n), [&](const FrameView& g) {
    ++seen;
    if (g.header.type != header.type || g.header.seq != header.seq ||
        !std::equal(g.payload.begin(), g.payload.end(), payload.begin(), payload.end())) {
      ++out.violations;
    }
  });
  if (seen != 1) ++out.violations;
}

}  // namespace

FuzzOutcome run_one(const std::uint8_t* data, std::size_t size) {
  FuzzOutcome out;
  if (size < 2) return out;
  const std::span<const std::uint8_t> rest(data + 1, size - 1);
  auto sink = [&](const FrameView& f) { on_frame(f, out); };
  switch (data[0] % 3) {
    case 0: {
      FrameDecoder dec;
      const std::size_t split = std::min<std::size_t>(rest[0], rest.size());
      dec.feed(rest.first(split), sink);
      dec.feed(rest.subspan(split), sink);
      const auto& s = dec.stats();
      if (s.frames_ok != out.frames) ++out.violations;
      break;
    }
    case 1: {
      FrameDecoder dec;
      for (std::size_t off = 0; off < rest.size(); off += kHidReportSize) {
        (void)hid_feed_report(rest.subspan(off, std::min(kHidReportSize, rest.size() - off)), dec, sink);
      }
      break;
    }
    default:
      check_payload(static_cast<MsgType>(rest[0]), rest.subspan(1), out);
      break;
  }
  return out;
}

}  // namespace calib::proto::fuzz
