// SPDX-License-Identifier: MIT
// Unit tests of the device-side request handler through the wire codec: every request
// gets its reply or a NAK with the right code, and the calibration write path goes
// through the two-slot store.
#include "firmware.hpp"

#include <gtest/gtest.h>

#include <random>

namespace calib::mock {
namespace {

using proto::MsgType;
using proto::NakCode;

struct Reply {
  proto::FrameHeader header;
  std::vector<std::uint8_t> payload;
};

class FirmwareTest : public ::testing::Test {
 protected:
  FirmwareConfig config() {
    FirmwareConfig c;
    c.info.vendor = "calibd";
    c.info.model = "MOCK-IMU1";
    c.info.serial = "MOCK-1-0";
    c.info.firmware = "mock-1.0.0";
    c.info.range_g = 16;
    c.info.counts_per_g = 2048.0F;
    c.info.rates_hz = {100, 1000, 8000};
    c.info.rate_hz = 100;
    c.info.capabilities = proto::kCapCalibratedOutput | proto::kCapFlashCalibration;
    c.info.flash_slots = 2;
    return c;
  }

  std::vector<Reply> send(Firmware& fw, MsgType type, std::span<const std::uint8_t> payload = {}) {
    proto::EncodedFrame frame{};
    const auto n = proto::encode_frame(type, seq_, payload, frame);
    EXPECT_TRUE(n);
    std::vector<Reply> replies;
    decoder_.feed(std::span(frame.data(), *n), [&](const proto::FrameView& v) {
      std::vector<std::uint8_t> out;
      fw.handle(v, out);
      proto::FrameDecoder d;
      d.feed(out, [&](const proto::FrameView& r) {
        replies.push_back({r.header, std::vector<std::uint8_t>(r.payload.begin(), r.payload.end())});
      });
    });
    EXPECT_EQ(replies.size(), 1U) << "exactly one reply per request";
    if (!replies.empty()) {
      EXPECT_EQ(replies[0].header.seq, seq_) << "replies carry the request's seq";
    }
    ++seq_;
    return replies;
  }

  NakCode nak_code(const std::vector<Reply>& r) {
    EXPECT_EQ(r.at(0).header.type, MsgType::kNak);
    return proto::parse_nak(r.at(0).payload).value().code;
  }

  std::vector<std::uint8_t> u32(std::uint32_t v) {
    proto::PayloadBuffer b{};
    const std::size_t n = proto::encode_u32(v, b);
    return {b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n)};
  }

  std::vector<std::uint8_t> record_bytes(const cal_record& r) {
    proto::PayloadBuffer b{};
    const std::size_t n = proto::encode_cal_record(r, b);
    return {b.begin(), b.begin() + static_cast<std::ptrdiff_t>(n)};
  }

  static cal_record record(std::uint32_t gen) {
    cal_record r{};
    r.generation = gen;
    r.model_id = CAL_MODEL_M9;
    r.matrix[0] = r.matrix[4] = r.matrix[8] = 0.0048F;
    r.g_mps2 = 9.80665F;
    r.ref_temp_c = 25.0F;
    return r;
  }

  NorFlash flash_{kFlashBytes, 16};
  proto::FrameDecoder decoder_;
  std::uint16_t seq_ = 1;
};

TEST_F(FirmwareTest, InfoRateAndStreamControl) {
  Firmware fw(config(), flash_);
  auto info = send(fw, MsgType::kGetInfo);
  ASSERT_EQ(info[0].header.type, MsgType::kInfo);
  EXPECT_EQ(proto::parse_info(info[0].payload).value(), config().info);
  EXPECT_EQ(nak_code(send(fw, MsgType::kSetRate, u32(123))), NakCode::kBadValue);
  EXPECT_EQ(send(fw, MsgType::kSetRate, u32(1000))[0].header.type, MsgType::kAck);
  EXPECT_EQ(fw.rate_hz(), 1000U);
  EXPECT_EQ(send(fw, MsgType::kStreamStart)[0].header.type, MsgType::kAck);
  EXPECT_TRUE(fw.streaming());
  EXPECT_EQ(nak_code(send(fw, MsgType::kSetRate, u32(100))), NakCode::kBusy);
  EXPECT_EQ(send(fw, MsgType::kStreamStop)[0].header.type, MsgType::kAck);
  EXPECT_FALSE(fw.streaming());
  const auto ack = proto::parse_ack(send(fw, MsgType::kStreamStop)[0].payload);
  ASSERT_TRUE(ack);
  EXPECT_EQ(ack->acked_type, MsgType::kStreamStop);
}

TEST_F(FirmwareTest, MalformedAndUnknownRequestsAreNaked) {
  Firmware fw(config(), flash_);
  const std::uint8_t junk[2] = {1, 2};
  EXPECT_EQ(nak_code(send(fw, MsgType::kGetInfo, junk)), NakCode::kBadLength);
  EXPECT_EQ(nak_code(send(fw, MsgType::kSetRate, junk)), NakCode::kBadLength);
  EXPECT_EQ(nak_code(send(fw, MsgType::kInfo)), NakCode::kUnknownType);
  EXPECT_EQ(nak_code(send(fw, static_cast<MsgType>(0x55))), NakCode::kUnknownType);
  const std::uint8_t mode = 7;
  EXPECT_EQ(nak_code(send(fw, MsgType::kSetOutputMode, std::span(&mode, 1))), NakCode::kBadValue);
  const std::uint8_t cal = 1;
  EXPECT_EQ(nak_code(send(fw, MsgType::kSetOutputMode, std::span(&cal, 1))), NakCode::kRecordInvalid)
      << "calibrated output needs an active record";
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalStage, junk)), NakCode::kBadLength);
  auto bad = record_bytes(record(1));
  bad[20] ^= 0x40;  // CRC now wrong
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalStage, bad)), NakCode::kRecordInvalid);
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalCommit, u32(1))), NakCode::kNoStaged);
  EXPECT_EQ(fw.naks_sent(), 9U);
}

TEST_F(FirmwareTest, StageCommitConfirmRebootAndGenerations) {
  Firmware fw(config(), flash_);
  auto none = proto::parse_cal_info(send(fw, MsgType::kCalRead)[0].payload);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_record);
  EXPECT_EQ(none->active_slot, 0xFF);

  EXPECT_EQ(send(fw, MsgType::kCalStage, record_bytes(record(3)))[0].header.type, MsgType::kAck);
  auto staged = proto::parse_cal_info(send(fw, MsgType::kCalReadStaged)[0].payload);
  ASSERT_TRUE(staged);
  EXPECT_EQ(staged->generation, 3U);
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalCommit, u32(4))), NakCode::kGenerationMismatch);
  auto committed = proto::parse_cal_info(send(fw, MsgType::kCalCommit, u32(3))[0].payload);
  ASSERT_TRUE(committed);
  EXPECT_EQ(committed->generation, 3U);
  EXPECT_TRUE(committed->has_record);
  EXPECT_EQ(fw.flash_ops_last_update(), 1U + 128U / 16U + 1U);  // erase + record + marker
  EXPECT_EQ(send(fw, MsgType::kCalConfirm, u32(3))[0].header.type, MsgType::kCalInfo);
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalConfirm, u32(2))), NakCode::kGenerationMismatch);

  // A stale generation is refused before touching flash.
  EXPECT_EQ(send(fw, MsgType::kCalStage, record_bytes(record(3)))[0].header.type, MsgType::kAck);
  const std::uint64_t ops = flash_.ops();
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalCommit, u32(3))), NakCode::kGenerationMismatch);
  EXPECT_EQ(flash_.ops(), ops);

  const std::uint8_t cal = 1;
  EXPECT_EQ(send(fw, MsgType::kSetOutputMode, std::span(&cal, 1))[0].header.type, MsgType::kAck);
  EXPECT_EQ(fw.output_mode(), proto::OutputMode::kCalibrated);
  EXPECT_EQ(send(fw, MsgType::kReboot)[0].header.type, MsgType::kAck);
  EXPECT_EQ(fw.output_mode(), proto::OutputMode::kRaw) << "reboot restores power-on state";
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalReadStaged)), NakCode::kNoStaged);
  auto after = proto::parse_cal_info(send(fw, MsgType::kCalRead)[0].payload);
  ASSERT_TRUE(after);
  EXPECT_EQ(after->generation, 3U);

  // A second firmware on the same flash (power cycle) boots the same record.
  Firmware fw2(config(), flash_);
  ASSERT_TRUE(fw2.active_record());
  EXPECT_EQ(fw2.active_record()->generation, 3U);
}

TEST_F(FirmwareTest, NakWritesRefusesStageAndCommit) {
  FirmwareConfig c = config();
  c.nak_writes = true;
  Firmware fw(c, flash_);
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalStage, record_bytes(record(1)))), NakCode::kWriteRefused);
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalCommit, u32(1))), NakCode::kWriteRefused);
  EXPECT_EQ(fw.writes_refused(), 2U);
  EXPECT_EQ(flash_.ops(), 0U);
}

TEST_F(FirmwareTest, SilentCalReadLeavesOnlyCalReadUnanswered) {
  FirmwareConfig c = config();
  c.silent_cal_read = true;
  Firmware fw(c, flash_);
  proto::EncodedFrame frame{};
  const auto n = proto::encode_frame(MsgType::kCalRead, 77, {}, frame);
  ASSERT_TRUE(n);
  std::vector<std::uint8_t> out;
  int frames = 0;
  proto::FrameDecoder d;
  d.feed(std::span(frame.data(), *n), [&](const proto::FrameView& v) {
    ++frames;
    fw.handle(v, out);
  });
  EXPECT_EQ(frames, 1);
  EXPECT_TRUE(out.empty()) << "CAL_READ must get no reply at all";
  EXPECT_EQ(send(fw, MsgType::kGetInfo).at(0).header.type, MsgType::kInfo);
  EXPECT_EQ(send(fw, MsgType::kCalStage, record_bytes(record(1))).at(0).header.type, MsgType::kAck);
}

TEST_F(FirmwareTest, FlashFailureDuringCommitIsAFlashErrorNak) {
  Firmware fw(config(), flash_);
  EXPECT_EQ(send(fw, MsgType::kCalStage, record_bytes(record(1)))[0].header.type, MsgType::kAck);
  flash_.arm_power_cut(flash_.ops() + 2, TornMode::kOneBit, [] {});  // in-process: ops fail after
  EXPECT_EQ(nak_code(send(fw, MsgType::kCalCommit, u32(1))), NakCode::kFlashError);
  auto info = proto::parse_cal_info(send(fw, MsgType::kCalRead)[0].payload);
  ASSERT_TRUE(info);
  EXPECT_FALSE(info->has_record);
}

TEST_F(FirmwareTest, RandomRequestsAlwaysGetExactlyOneReply) {
  Firmware fw(config(), flash_);
  std::mt19937 rng(11);
  const MsgType requests[] = {MsgType::kGetInfo,    MsgType::kSetRate,       MsgType::kStreamStart,
                              MsgType::kStreamStop, MsgType::kSetOutputMode, MsgType::kCalRead,
                              MsgType::kCalStage,   MsgType::kCalReadStaged, MsgType::kCalCommit,
                              MsgType::kCalConfirm, MsgType::kInfo,          MsgType::kNak};
  for (int i = 0; i < 20000; ++i) {
    const MsgType type = (i % 3 == 0) ? static_cast<MsgType>(rng() & 0xFF) : requests[rng() % std::size(requests)];
    std::vector<std::uint8_t> payload(rng() % 3 == 0 ? CAL_RECORD_SIZE : rng() % 8);
    for (auto& b : payload) b = static_cast<std::uint8_t>(rng());
    if (type == MsgType::kReboot) continue;  // covered above; keeps the state evolving
    const auto replies = send(fw, type, payload);
    ASSERT_EQ(replies.size(), 1U) << "type " << static_cast<int>(type);
    const MsgType t = replies[0].header.type;
    EXPECT_TRUE(t == MsgType::kAck || t == MsgType::kNak || t == MsgType::kInfo || t == MsgType::kCalInfo);
  }
}

}  // namespace
}  // namespace calib::mock
