// SPDX-License-Identifier: MIT
// MAVLink codec: the real ArduPilot heartbeat and the v2 vectors of device-protocols §3.1
// decode and re-encode byte for byte; the parser resyncs on garbage, rejects CRC errors,
// zero-fills truncated payloads, skips signatures; parameter names; the passive probe.
#include <gtest/gtest.h>

#include <random>

#include "hex.hpp"
#include "mavlink/frame.hpp"
#include "mavlink/messages.hpp"
#include "mavlink/params.hpp"
#include "mavlink/probe.hpp"

namespace calib::drivers::mavlink {
namespace {

using test::hex;

const std::vector<std::uint8_t> kHeartbeatV1 = hex("FE 09 4E 01 01 00 00 00 00 00 02 03 51 04 03 1C 7F");
const std::vector<std::uint8_t> kParamSetV2 =
    hex("FD 17 00 00 00 FF BE 17 00 00 CD CC CC 3D 01 01 49 4E 53 5F 41 43 43 4F 46 46 53 5F 58 00 00 00 09 E4 9F");
const std::vector<std::uint8_t> kParamValueV2 = hex(
    "FD 19 00 00 00 01 01 16 00 00 CD CC CC 3D E8 03 2A 00 49 4E 53 5F 41 43 43 4F 46 46 53 5F 58 00 00 00 09 11 31");
const std::vector<std::uint8_t> kSetIntervalV2 =
    hex("FD 20 00 00 00 FF BE 4C 00 00 00 00 D8 41 00 40 9C 46 00×20 FF 01 01 01 1A 34");

std::vector<Frame> parse_all(std::span<const std::uint8_t> bytes, FrameParser* parser = nullptr) {
  FrameParser local;
  FrameParser& p = parser ? *parser : local;
  std::vector<Frame> out;
  p.feed(bytes, [&](const Frame& f) { out.push_back(f); });
  return out;
}

TEST(MavlinkCrc, ReproducesTheRealHeartbeatCrc) {
  std::uint16_t crc = crc_x25(std::span(kHeartbeatV1).subspan(1, 5 + 9));
  crc = crc_x25_byte(50, crc);
  EXPECT_EQ(crc, 0x7F1C);
  EXPECT_EQ(crc_x25(hex("31 32 33 34 35 36 37 38 39")), 0x6F91);  // CRC-16/MCRF4XX check value
}

TEST(MavlinkVectors, RealArduPilotHeartbeatDecodesAndEncodes) {
  auto frames = parse_all(kHeartbeatV1);
  ASSERT_EQ(frames.size(), 1U);
  const Frame& f = frames[0];
  EXPECT_EQ(f.version, 1);
  EXPECT_EQ(f.seq, 0x4E);
  EXPECT_EQ(f.sysid, 1);
  auto hb = decode_heartbeat(f);
  ASSERT_TRUE(hb);
  EXPECT_EQ(hb->custom_mode, 0U);
  EXPECT_EQ(hb->type, 2);
  EXPECT_EQ(hb->autopilot, kAutopilotArduPilot);
  EXPECT_EQ(hb->base_mode, 0x51);
  EXPECT_EQ(hb->system_status, 4);
  EXPECT_EQ(hb->mavlink_version, 3);
  auto bytes = encode_frame({1, 0x4E, 1, 1}, kHeartbeat, encode(*hb));
  ASSERT_TRUE(bytes);
  EXPECT_EQ(*bytes, kHeartbeatV1);
}

TEST(MavlinkVectors, ParamSetDecodesAndEncodes) {
  auto frames = parse_all(kParamSetV2);
  ASSERT_EQ(frames.size(), 1U);
  auto m = decode_param_set(frames[0]);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->param_id, "INS_ACCOFFS_X");
  EXPECT_FLOAT_EQ(m->value, 0.1f);
  EXPECT_EQ(m->target_system, 1);
  EXPECT_EQ(m->target_component, 1);
  EXPECT_EQ(m->param_type, kParamTypeReal32);
  ParamSet set{1, 1, "INS_ACCOFFS_X", 0.1f, kParamTypeReal32};
  auto payload = encode(set);
  ASSERT_TRUE(payload);
  auto bytes = encode_frame({2, 0, 255, 190}, kParamSet, *payload);
  ASSERT_TRUE(bytes);
  EXPECT_EQ(*bytes, kParamSetV2);
}

TEST(MavlinkVectors, ParamValueDecodesAndEncodes) {
  auto frames = parse_all(kParamValueV2);
  ASSERT_EQ(frames.size(), 1U);
  auto m = decode_param_value(frames[0]);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->param_id, "INS_ACCOFFS_X");
  EXPECT_FLOAT_EQ(m->value, 0.1f);
  EXPECT_EQ(m->param_count, 1000);
  EXPECT_EQ(m->param_index, 42);
  auto payload = encode(*m);
  ASSERT_TRUE(payload);
  auto bytes = encode_frame({2, 0, 1, 1}, kParamValue, *payload);
  ASSERT_TRUE(bytes);
  EXPECT_EQ(*bytes, kParamValueV2);
}

TEST(MavlinkVectors, SetMessageIntervalIsTruncatedAndZeroFilled) {
  auto frames = parse_all(kSetIntervalV2);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].wire_len, 32);
  ASSERT_EQ(frames[0].payload.size(), 33U);
  auto m = decode_command_long(frames[0]);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->command, kCmdSetMessageInterval);
  EXPECT_FLOAT_EQ(m->param[0], 27.0f);
  EXPECT_FLOAT_EQ(m->param[1], 20000.0f);
  EXPECT_EQ(m->confirmation, 0);
  auto bytes = encode_frame({2, 0, 255, 190}, kCommandLong, encode(set_message_interval(1, 1, kRawImu, 20000.0f)));
  ASSERT_TRUE(bytes);
  EXPECT_EQ(*bytes, kSetIntervalV2);
}

TEST(MavlinkParser, ResyncsThroughGarbageAndFakeStartBytes) {
  std::vector<std::uint8_t> stream = hex("FD FE 00 13 FD 05 FE");  // fake starts, one truncated
  stream.insert(stream.end(), kHeartbeatV1.begin(), kHeartbeatV1.end());
  stream.insert(stream.end(), {0xFD, 0x19, 0x00});  // a header cut short by the next frame
  stream.insert(stream.end(), kParamValueV2.begin(), kParamValueV2.end());
  std::mt19937 rng(7);
  for (int i = 0; i < 200; ++i) stream.push_back(static_cast<std::uint8_t>(rng()));
  stream.insert(stream.end(), kSetIntervalV2.begin(), kSetIntervalV2.end());
  // Byte-at-a-time and all-at-once must agree.
  for (std::size_t chunk : {std::size_t{1}, std::size_t{7}, stream.size()}) {
    FrameParser p;
    std::vector<std::uint32_t> ids;
    for (std::size_t at = 0; at < stream.size(); at += chunk) {
      const auto n = std::min(chunk, stream.size() - at);
      p.feed(std::span(stream).subspan(at, n), [&](const Frame& f) { ids.push_back(f.msgid); });
    }
    ASSERT_GE(ids.size(), 3U) << chunk;
    EXPECT_EQ(ids.front(), kHeartbeat);
    EXPECT_EQ(ids[1], kParamValue);
    EXPECT_EQ(ids.back(), kCommandLong);
  }
}

TEST(MavlinkParser, RejectsABadCrcAndFindsTheNextFrame) {
  auto bad = kParamSetV2;
  bad[12] ^= 0x01;
  bad.insert(bad.end(), kHeartbeatV1.begin(), kHeartbeatV1.end());
  FrameParser p;
  auto frames = parse_all(bad, &p);
  ASSERT_EQ(frames.size(), 1U);
  EXPECT_EQ(frames[0].msgid, kHeartbeat);
  EXPECT_EQ(p.stats().crc_errors, 1U);
}

TEST(MavlinkParser, SkipsTheSignatureOfSignedFrames) {
  auto signed_frame = kParamValueV2;
  signed_frame[2] = kIncompatSigned;
  // Recompute the CRC over the changed header.
  std::uint16_t crc = crc_x25(std::span(signed_frame).subspan(1, 9 + 0x19));
  crc = crc_x25_byte(220, crc);
  signed_frame[signed_frame.size() - 2] = static_cast<std::uint8_t>(crc);
  signed_frame[signed_frame.size() - 1] = static_cast<std::uint8_t>(crc >> 8);
  signed_frame.insert(signed_frame.end(), 13, 0xFE);  // signature bytes that look like STX
  signed_frame.insert(signed_frame.end(), kHeartbeatV1.begin(), kHeartbeatV1.end());
  auto frames = parse_all(signed_frame);
  ASSERT_EQ(frames.size(), 2U);
  EXPECT_EQ(frames[0].msgid, kParamValue);
  EXPECT_EQ(frames[1].msgid, kHeartbeat);
}

TEST(MavlinkMessages, ImuMessagesRoundTripInV1AndV2) {
  RawImu raw{123456789ULL, {-1000, 2, 1001}, {3, -4, 5}, {6, 7, -8}, 1, 2534};
  ScaledImu s2{4242, {12, -980, 5}, {1, 2, 3}, {0, 0, 0}, -150};
  HighresImu hr;
  hr.time_usec = 99;
  hr.acc_mps2 = {0.5f, -0.25f, 9.80665f};
  hr.temperature_c = 31.5f;
  hr.fields_updated = 0x1FFF;
  hr.id = 2;
  for (int version : {1, 2}) {
    std::vector<std::uint8_t> stream;
    for (auto [id, payload] :
         {std::pair{kRawImu, encode(raw)}, std::pair{kScaledImu2, encode(s2)}, std::pair{kHighresImu, encode(hr)}}) {
      auto b = encode_frame({version, 1, 1, 1}, id, payload);
      ASSERT_TRUE(b);
      stream.insert(stream.end(), b->begin(), b->end());
    }
    auto frames = parse_all(stream);
    ASSERT_EQ(frames.size(), 3U);
    auto r = decode_raw_imu(frames[0]);
    ASSERT_TRUE(r);
    EXPECT_EQ(r->time_usec, raw.time_usec);
    EXPECT_EQ(r->acc, raw.acc);
    EXPECT_EQ(r->gyro, raw.gyro);
    EXPECT_EQ(r->mag, raw.mag);
    // v1 frames carry no extension fields: they decode as zero.
    EXPECT_EQ(r->id, version == 2 ? 1 : 0);
    EXPECT_EQ(r->temperature_cdeg, version == 2 ? 2534 : 0);
    auto s = decode_scaled_imu(frames[1]);
    ASSERT_TRUE(s);
    EXPECT_EQ(s->acc_mg, s2.acc_mg);
    EXPECT_EQ(s->temperature_cdeg, version == 2 ? -150 : 0);
    auto h = decode_highres_imu(frames[2]);
    ASSERT_TRUE(h);
    EXPECT_EQ(h->acc_mps2, hr.acc_mps2);
    EXPECT_FLOAT_EQ(h->temperature_c, 31.5f);
    EXPECT_EQ(h->fields_updated, 0x1FFF);
    EXPECT_EQ(h->id, version == 2 ? 2 : 0);
    EXPECT_FALSE(decode_heartbeat(frames[0]));
  }
}

TEST(MavlinkMessages, CommandAckAndParamRequestsRoundTrip) {
  CommandAck ack{kCmdPreflightStorage, kResultAccepted, 0, 0, 255, 190};
  auto b = encode_frame({2, 9, 1, 1}, kCommandAck, encode(ack));
  ASSERT_TRUE(b);
  EXPECT_EQ((*b)[1], 10);  // ends in the non-zero target ids: nothing to trim
  auto short_ack = encode_frame({2, 9, 1, 1}, kCommandAck, encode(CommandAck{kCmdPreflightStorage, 0, 0, 0, 0, 0}));
  ASSERT_TRUE(short_ack);
  EXPECT_EQ((*short_ack)[1], 1);  // F5 00 00.. → F5: trailing zeros trimmed
  auto frames = parse_all(*b);
  ASSERT_EQ(frames.size(), 1U);
  auto a = decode_command_ack(frames[0]);
  ASSERT_TRUE(a);
  EXPECT_EQ(a->command, kCmdPreflightStorage);
  EXPECT_EQ(a->target_system, 255);

  auto rr = encode(ParamRequestRead{1, 1, "CAL_ACC0_XSCALE", -1});
  ASSERT_TRUE(rr);
  auto fr = encode_frame({2, 0, 255, 190}, kParamRequestRead, *rr);
  ASSERT_TRUE(fr);
  frames = parse_all(*fr);
  ASSERT_EQ(frames.size(), 1U);
  auto r = decode_param_request_read(frames[0]);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->param_id, "CAL_ACC0_XSCALE");
  EXPECT_EQ(r->param_index, -1);
}

TEST(MavlinkMessages, ParamIdOfSixteenCharsHasNoNul) {
  auto w = param_id_to_wire("ABCDEFGHIJKLMNOP");
  ASSERT_TRUE(w);
  EXPECT_EQ(param_id_from_wire(*w), "ABCDEFGHIJKLMNOP");
  EXPECT_FALSE(param_id_to_wire("ABCDEFGHIJKLMNOPQ"));
  EXPECT_FALSE(param_id_to_wire(""));
}

TEST(MavlinkParams, NamesPerAutopilotAndInstance) {
  auto a0 = accel_param_names(Autopilot::kArduPilot, 0);
  ASSERT_TRUE(a0);
  EXPECT_EQ(a0->offset[0], "INS_ACCOFFS_X");
  EXPECT_EQ(a0->scale[2], "INS_ACCSCAL_Z");
  EXPECT_EQ(a0->id, "INS_ACC_ID");
  auto a2 = accel_param_names(Autopilot::kArduPilot, 2);
  ASSERT_TRUE(a2);
  EXPECT_EQ(a2->offset[1], "INS_ACC3OFFS_Y");
  EXPECT_EQ(a2->scale[0], "INS_ACC3SCAL_X");
  EXPECT_EQ(a2->id, "INS_ACC3_ID");
  auto p1 = accel_param_names(Autopilot::kPx4, 1);
  ASSERT_TRUE(p1);
  EXPECT_EQ(p1->offset[2], "CAL_ACC1_ZOFF");
  EXPECT_EQ(p1->scale[1], "CAL_ACC1_YSCALE");
  EXPECT_EQ(p1->id, "CAL_ACC1_ID");
  EXPECT_FALSE(accel_param_names(Autopilot::kPx4, 3));
  for (const auto& n : {*a0, *a2, *p1}) {
    for (const auto& s : n.scale) EXPECT_TRUE(param_id_to_wire(s)) << s;
  }
}

TEST(MavlinkParams, IntegerParamsAndCorrectionInverse) {
  EXPECT_EQ(param_int_from_float(param_int_to_float(1310988, Autopilot::kPx4), Autopilot::kPx4), 1310988);
  EXPECT_EQ(param_int_from_float(2753028.0f, Autopilot::kArduPilot), 2753028);
  EXPECT_NE(param_int_to_float(1310988, Autopilot::kPx4), 1310988.0f);
  BoardAccelCal cal{{0.2, -0.1, 0.3}, {1.01, 0.99, 1.02}};
  const std::array<double, 3> raw{0.5, -9.0, 1.5};
  auto back = uncorrect_accel(correct_accel(raw, cal), cal);
  ASSERT_TRUE(back);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR((*back)[i], raw[i], 1e-12);
  cal.scale[1] = 0.0;
  EXPECT_FALSE(uncorrect_accel(raw, cal));
}

TEST(MavlinkProbe, ClassifiesByHeartbeatAutopilot) {
  Probe ap;
  EXPECT_EQ(ap.feed(std::span(kHeartbeatV1).first(8)).verdict, ProbeVerdict::kNeedMore);
  auto r = ap.feed(std::span(kHeartbeatV1).subspan(8));
  EXPECT_EQ(r.verdict, ProbeVerdict::kArduPilot);
  EXPECT_EQ(r.sysid, 1);
  EXPECT_EQ(r.version, 1);

  Heartbeat px4{0, 2, kAutopilotPx4, 0, 3, 3};
  Heartbeat gcs{0, kMavTypeGcs, kAutopilotInvalid, 0, 0, 3};
  std::vector<std::uint8_t> stream = *encode_frame({2, 0, 255, 190}, kHeartbeat, encode(gcs));
  auto px = *encode_frame({2, 0, 1, 1}, kHeartbeat, encode(px4));
  stream.insert(stream.end(), px.begin(), px.end());
  Probe p;
  r = p.feed(stream);
  EXPECT_EQ(r.verdict, ProbeVerdict::kPx4);
  EXPECT_EQ(r.version, 2);

  Heartbeat other{0, 2, kAutopilotGeneric, 0, 3, 3};
  Probe o;
  EXPECT_EQ(o.feed(*encode_frame({2, 0, 1, 1}, kHeartbeat, encode(other))).verdict, ProbeVerdict::kOtherAutopilot);
}

TEST(MavlinkProbe, GarbageAndTextAreNotMavlink) {
  Probe p(512);
  std::mt19937 rng(3);
  std::vector<std::uint8_t> junk(600);
  for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
  EXPECT_EQ(p.feed(junk).verdict, ProbeVerdict::kNotMavlink);
  Probe t(512);
  std::string text;
  while (text.size() < 600) text += "0.01,0.02,0.98\r\n";
  EXPECT_EQ(t.feed(std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size())).verdict,
            ProbeVerdict::kNotMavlink);
}

}  // namespace
}  // namespace calib::drivers::mavlink
