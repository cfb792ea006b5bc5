// SPDX-License-Identifier: MIT
// Golden frames both ways: the frozen bytes in proto/wire/examples decode and parse to the
// documented values, and encoding those values reproduces the frozen bytes exactly.
#include "calib/proto/golden.hpp"

#include <gtest/gtest.h>

#include <cstring>

#include "calib/proto/wire.hpp"
#include "golden_cases.hpp"

namespace calib::proto {
namespace {

bool records_equal(const cal_record& a, const cal_record& b) {
  std::array<std::uint8_t, CAL_RECORD_SIZE> x{}, y{};
  cal_record_serialize(&a, x.data());
  cal_record_serialize(&b, y.data());
  return x == y;
}

void expect_batch_eq(const SampleBatch& got, const SampleBatch& want) {
  EXPECT_EQ(got.first_seq, want.first_seq);
  EXPECT_EQ(got.t0_us, want.t0_us);
  EXPECT_EQ(got.period_ns, want.period_ns);
  EXPECT_EQ(got.flags, want.flags);
  ASSERT_EQ(got.count, want.count);
  for (std::size_t i = 0; i < got.count; ++i) {
    EXPECT_EQ(got.samples[i], want.samples[i]) << "sample " << i;
  }
}

// Decodes exactly one frame from `bytes` and returns a copy of its header and payload.
struct Decoded {
  FrameHeader header;
  std::vector<std::uint8_t> payload;
};

std::vector<Decoded> decode_all(std::span<const std::uint8_t> bytes) {
  FrameDecoder dec;
  std::vector<Decoded> out;
  dec.feed(bytes, [&](const FrameView& f) { out.push_back({f.header, {f.payload.begin(), f.payload.end()}}); });
  return out;
}

TEST(Golden, EveryMessageTypeHasAGoldenFrame) {
  const auto cases = golden::all_cases();
  for (auto t : {MsgType::kGetInfo, MsgType::kInfo, MsgType::kSetRate, MsgType::kStreamStart, MsgType::kStreamStop,
                 MsgType::kSetOutputMode, MsgType::kReboot, MsgType::kSamples, MsgType::kCalRead, MsgType::kCalInfo,
                 MsgType::kCalStage, MsgType::kCalReadStaged, MsgType::kCalCommit, MsgType::kCalConfirm, MsgType::kAck,
                 MsgType::kNak}) {
    bool found = false;
    for (const auto& c : cases) found = found || c.type == t;
    EXPECT_TRUE(found) << msg_type_name(t);
  }
}

TEST(Golden, EncodingReproducesFrozenBytes) {
  for (const auto& c : golden::all_cases()) {
    SCOPED_TRACE(c.name);
    auto frozen = load_golden(c.name);
    ASSERT_TRUE(frozen) << frozen.error().message;
    EncodedFrame buf{};
    auto n = encode_frame(c.type, c.seq, c.payload, buf);
    ASSERT_TRUE(n);
    EXPECT_EQ(std::vector<std::uint8_t>(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(*n)), *frozen);
  }
}

TEST(Golden, FrozenBytesDecodeToHeaderAndPayload) {
  for (const auto& c : golden::all_cases()) {
    SCOPED_TRACE(c.name);
    auto frozen = load_golden(c.name);
    ASSERT_TRUE(frozen);
    ASSERT_EQ(frozen->back(), 0) << "a frame ends with its delimiter";
    auto frames = decode_all(*frozen);
    ASSERT_EQ(frames.size(), 1U);
    EXPECT_EQ(frames[0].header.version, kProtocolVersion);
    EXPECT_EQ(frames[0].header.type, c.type);
    EXPECT_EQ(frames[0].header.seq, c.seq);
    EXPECT_EQ(frames[0].payload, c.payload);
  }
}

std::vector<std::uint8_t> golden_payload(std::string_view name, MsgType type) {
  auto frozen = load_golden(name);
  if (!frozen) {
    ADD_FAILURE() << frozen.error().message;
    return {};
  }
  auto frames = decode_all(*frozen);
  if (frames.size() != 1 || frames[0].header.type != type) {
    ADD_FAILURE() << name << ": not one frame of the expected type";
    return {};
  }
  return frames[0].payload;
}

TEST(Golden, InfoParsesToDocumentedValues) {
  auto info = parse_info(golden_payload("info", MsgType::kInfo));
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(*info, golden::info());
  EXPECT_EQ(info->serial, "MK0000000007");
  EXPECT_EQ(info->rates_hz.size(), 8U);
}

TEST(Golden, SamplesParseAndExpandSeqAndTime) {
  SampleBatch b;
  ASSERT_TRUE(parse_samples(golden_payload("samples", MsgType::kSamples), b));
  expect_batch_eq(b, golden::samples_accel());
  EXPECT_EQ(b.samples[3].t_us, 1234567U + 3000U);
  ASSERT_TRUE(parse_samples(golden_payload("samples_gyro_temp", MsgType::kSamples), b));
  expect_batch_eq(b, golden::samples_gyro_temp());
  EXPECT_EQ(b.samples[1].seq, 0U) << "sequence numbers wrap at 2^32";
  EXPECT_EQ(b.samples[1].t_us, 9000000125ULL);
}

TEST(Golden, CalibrationMessagesParse) {
  auto info = parse_cal_info(golden_payload("cal_info", MsgType::kCalInfo));
  ASSERT_TRUE(info) << info.error().message;
  EXPECT_EQ(info->active_slot, 1);
  EXPECT_EQ(info->generation, 3U);
  ASSERT_TRUE(info->has_record);
  EXPECT_TRUE(records_equal(info->record, golden::record()));

  auto empty = parse_cal_info(golden_payload("cal_info_empty", MsgType::kCalInfo));
  ASSERT_TRUE(empty);
  EXPECT_FALSE(empty->has_record);
  EXPECT_EQ(empty->active_slot, 0xFF);

  auto staged = parse_cal_record(golden_payload("cal_stage", MsgType::kCalStage));
  ASSERT_TRUE(staged) << staged.error().message;
  EXPECT_EQ(staged->generation, golden::kCommitGeneration);

  auto commit = parse_u32(golden_payload("cal_commit", MsgType::kCalCommit));
  ASSERT_TRUE(commit);
  EXPECT_EQ(*commit, golden::kCommitGeneration);
  auto confirm = parse_u32(golden_payload("cal_confirm", MsgType::kCalConfirm));
  ASSERT_TRUE(confirm);
  EXPECT_EQ(*confirm, golden::kCommitGeneration);
}

TEST(Golden, ControlMessagesParse) {
  auto rate = parse_u32(golden_payload("set_rate", MsgType::kSetRate));
  ASSERT_TRUE(rate);
  EXPECT_EQ(*rate, golden::kRateHz);
  auto mode = parse_output_mode(golden_payload("set_output_mode", MsgType::kSetOutputMode));
  ASSERT_TRUE(mode);
  EXPECT_EQ(*mode, OutputMode::kCalibrated);
  auto ack = parse_ack(golden_payload("ack", MsgType::kAck));
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->acked_type, MsgType::kStreamStart);
  EXPECT_EQ(ack->acked_seq, 5);
  auto nak = parse_nak(golden_payload("nak", MsgType::kNak));
  ASSERT_TRUE(nak);
  EXPECT_EQ(nak->refused_type, MsgType::kCalCommit);
  EXPECT_EQ(nak->refused_seq, 9);
  EXPECT_EQ(nak->code, NakCode::kGenerationMismatch);
  for (auto name : {"get_info", "stream_start", "stream_stop", "reboot", "cal_read", "cal_read_staged"}) {
    auto frozen = load_golden(name);
    ASSERT_TRUE(frozen) << name;
    auto frames = decode_all(*frozen);
    ASSERT_EQ(frames.size(), 1U) << name;
    EXPECT_TRUE(frames[0].payload.empty()) << name;
  }
}

// A hand-checked frame, independent of the generator: GET_INFO seq 1.
// decoded 01 01 01 00 | crc32c LE; COBS has no zeros to stuff except the seq high byte.
TEST(Golden, GetInfoByHand) {
  const std::uint8_t decoded[] = {0x01, 0x01, 0x01, 0x00};
  const std::uint32_t crc = cal_crc32c(0, decoded, sizeof decoded);
  auto frozen = load_golden("get_info");
  ASSERT_TRUE(frozen);
  ASSERT_EQ(frozen->size(),
            10U);                 // 8 decoded bytes → 9 COBS bytes (no zero in the CRC) + delimiter
  EXPECT_EQ((*frozen)[0], 0x04);  // code: 3 data bytes then an implied zero
  EXPECT_EQ((*frozen)[1], 0x01);
  EXPECT_EQ((*frozen)[2], 0x01);
  EXPECT_EQ((*frozen)[3], 0x01);
  std::uint32_t got = 0;
  std::memcpy(&got, frozen->data() + 5, 4);
  EXPECT_EQ(got, crc);
  EXPECT_EQ((*frozen)[9], 0x00);
}

}  // namespace
}  // namespace calib::proto

namespace calib::proto {
namespace {

TEST(GoldenHex, ParsesCommentsWhitespaceAndCase) {
  auto b = parse_hex_text("# comment 00 11\n04 01 0a\tFF\r\n\n#\n00\n");
  ASSERT_TRUE(b);
  EXPECT_EQ(*b, (std::vector<std::uint8_t>{0x04, 0x01, 0x0a, 0xff, 0x00}));
  auto last = parse_hex_text("ab cd");  // no trailing newline
  ASSERT_TRUE(last);
  EXPECT_EQ(last->size(), 2U);
}

TEST(GoldenHex, RejectsMalformedText) {
  EXPECT_FALSE(parse_hex_text("0"));
  EXPECT_FALSE(parse_hex_text("012\n"));
  EXPECT_FALSE(parse_hex_text("0 1\n"));
  EXPECT_FALSE(parse_hex_text("zz\n"));
  EXPECT_FALSE(load_hex_file(golden_dir() / "no_such_frame.hex"));
}

TEST(GoldenHex, FormatThenParseRoundTrips) {
  std::vector<std::uint8_t> bytes(37);
  for (std::size_t i = 0; i < bytes.size(); ++i) bytes[i] = static_cast<std::uint8_t>(i * 7);
  const std::vector<std::string> comment = {"first", "", "third"};
  const std::string text = format_hex_file(comment, bytes);
  EXPECT_EQ(text.rfind("# first\n#\n# third\n", 0), 0U);
  auto back = parse_hex_text(text);
  ASSERT_TRUE(back);
  EXPECT_EQ(*back, bytes);
}

}  // namespace
}  // namespace calib::proto
