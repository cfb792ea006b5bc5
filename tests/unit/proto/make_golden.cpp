// SPDX-License-Identifier: MIT
// make_golden OUTDIR: writes one .hex golden frame per case of golden_cases.cpp. Run once to
// create proto/wire/examples; the files are then frozen and the tests compare against them.
#include <cstdio>
#include <fstream>

#include "calib/proto/golden.hpp"
#include "golden_cases.hpp"

namespace {

std::string hex_line(std::span<const std::uint8_t> bytes) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string s;
  for (std::size_t i = 0; i < bytes.size(); ++i) {
    if (i != 0) s += ' ';
    s += kDigits[bytes[i] >> 4];
    s += kDigits[bytes[i] & 0x0F];
  }
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace calib::proto;
  if (argc != 2) {
    std::fprintf(stderr, "usage: make_golden OUTDIR\n");
    return 2;
  }
  for (const auto& c : golden::all_cases()) {
    EncodedFrame frame{};
    auto n = encode_frame(c.type, c.seq, c.payload, frame);
    if (!n) {
      std::fprintf(stderr, "%s: %s\n", c.name.c_str(), n.error().message.c_str());
      return 1;
    }
    char head[128];
    std::snprintf(head, sizeof head, "%s (type 0x%02x), %s, seq %u (0x%04x)",
                  std::string(msg_type_name(c.type)).c_str(), static_cast<unsigned>(c.type), c.direction.c_str(), c.seq,
                  c.seq);
    std::vector<std::string> comment = {"calibd wire protocol v1 golden frame: " + c.name, head, "payload fields:"};
    for (const auto& f : c.fields) comment.push_back("  " + f);
    std::vector<std::uint8_t> decoded(kHeaderSize);
    decoded[0] = kProtocolVersion;
    decoded[1] = static_cast<std::uint8_t>(c.type);
    decoded[2] = static_cast<std::uint8_t>(c.seq);
    decoded[3] = static_cast<std::uint8_t>(c.seq >> 8);
    decoded.insert(decoded.end(), c.payload.begin(), c.payload.end());
    comment.push_back("decoded frame (" + std::to_string(decoded.size() + 4) +
                      " bytes) = header | payload | crc32c LE:");
    comment.push_back("  header  " + hex_line(std::span(decoded).first(kHeaderSize)));
    for (std::size_t off = kHeaderSize; off < decoded.size(); off += 16) {
      comment.push_back("  payload " +
                        hex_line(std::span(decoded).subspan(off, std::min<std::size_t>(16, decoded.size() - off))));
    }
    const std::uint32_t crc = cal_crc32c(0, decoded.data(), decoded.size());
    char crc_line[64];
    std::snprintf(crc_line, sizeof crc_line, "  crc32c  0x%08x", crc);
    comment.push_back(crc_line);
    comment.push_back("encoded frame (" + std::to_string(*n) + " bytes, COBS, ends with the 0x00 delimiter):");
    std::ofstream out(std::string(argv[1]) + "/" + c.name + ".hex");
    out << format_hex_file(comment, std::span(frame).first(*n));
    if (!out) {
      std::fprintf(stderr, "%s: write failed\n", c.name.c_str());
      return 1;
    }
  }
  return 0;
}
