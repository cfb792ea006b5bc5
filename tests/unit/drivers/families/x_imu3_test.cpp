// SPDX-License-Identifier: MIT
// x-IMU3 codec: the vectors of device-protocols §1 byte for byte (binary Inertial, ASCII
// Inertial, stuffing, Temperature, ping reply, setting read, error object); the real
// 673B204B recording re-encoded as ASCII and binary streams (with command responses and a
// torn first message) recovers every sample; raw recovery from the device's calibration;
// the probe classifier.
#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <random>
#include <sstream>

#include "hex.hpp"
#include "test_paths.hpp"
#include "x_imu3/commands.hpp"
#include "x_imu3/data_messages.hpp"
#include "x_imu3/framing.hpp"
#include "x_imu3/probe.hpp"

namespace calib::drivers::ximu3 {
namespace {

using test::hex;

std::vector<std::uint8_t> bytes(std::string_view s) {
  return {s.begin(), s.end()};
}

std::vector<std::vector<std::uint8_t>> split(std::span<const std::uint8_t> stream, std::size_t chunk = 1) {
  MessageSplitter sp;
  std::vector<std::vector<std::uint8_t>> out;
  for (std::size_t at = 0; at < stream.size(); at += chunk) {
    sp.feed(stream.subspan(at, std::min(chunk, stream.size() - at)),
            [&](std::span<const std::uint8_t> m) { out.emplace_back(m.begin(), m.end()); });
  }
  return out;
}

std::string fixture(const std::string& name) {
  return calib::test::source_dir() + "/tests/fixtures/x-imu3/logged-673B204B-udp/" + name;
}

// The real recording's Inertial.csv rows.
std::vector<InertialSample> read_inertial_csv() {
  std::ifstream in(fixture("Inertial.csv"));
  std::string line;
  std::getline(in, line);  // header
  std::vector<InertialSample> out;
  while (std::getline(in, line)) {
    std::istringstream ls(line);
    std::string f;
    std::vector<std::string> fields;
    while (std::getline(ls, f, ',')) fields.push_back(f);
    if (fields.size() != 7) continue;
    InertialSample s;
    s.timestamp_us = std::stoull(fields[0]);
    for (std::size_t i = 0; i < 3; ++i) {
      s.gyro_dps[i] = std::stod(fields[1 + i]);
      s.accel_g[i] = std::stod(fields[4 + i]);
    }
    out.push_back(s);
  }
  return out;
}

TEST(XImu3Vectors, BinaryInertialOfTheManual) {
  const auto wire = hex("C9 40 42 0F 00 00 00 00 00 | 00×20 | 00 00 80 3F | 0A");
  ASSERT_EQ(wire.size(), 34U);
  InertialSample s;
  s.timestamp_us = 1'000'000;
  s.accel_g = {0.0, 0.0, 1.0};
  EXPECT_EQ(encode_binary_data(from_inertial(s)), wire);
  auto msgs = split(wire);
  ASSERT_EQ(msgs.size(), 1U);
  EXPECT_EQ(message_kind(msgs[0]), MessageKind::kBinary);
  auto m = parse_data(msgs[0]);
  ASSERT_TRUE(m);
  auto in = to_inertial(*m);
  ASSERT_TRUE(in);
  EXPECT_EQ(in->timestamp_us, 1'000'000U);
  EXPECT_EQ(in->accel_g[2], 1.0);
  EXPECT_EQ(in->gyro_dps[0], 0.0);
}

TEST(XImu3Vectors, AsciiInertialOfTheManual) {
  const std::string wire = "I,1000000,0.0000,0.0000,0.0000,0.0000,0.0000,1.0000\n";
  InertialSample s;
  s.timestamp_us = 1'000'000;
  s.accel_g = {0.0, 0.0, 1.0};
  EXPECT_EQ(encode_ascii_data(from_inertial(s)), bytes(wire));
  auto msgs = split(bytes(wire));
  ASSERT_EQ(msgs.size(), 1U);
  auto m = parse_data(msgs[0]);
  ASSERT_TRUE(m);
  EXPECT_EQ(m->id, 'I');
  EXPECT_EQ(m->args.size(), 6U);
  EXPECT_EQ(m->args[5], 1.0);
}

TEST(XImu3Vectors, StuffingAndTemperature) {
  // "45 0A 41 .. 0A becomes 45 DB DC 41 .. 0A", and DB itself is escaped.
  EXPECT_EQ(stuff(hex("45 0A 41 DB")), hex("45 DB DC 41 DB DD 0A"));
  auto u = unstuff(hex("45 DB DC 41 DB DD"));
  ASSERT_TRUE(u);
  EXPECT_EQ(*u, hex("45 0A 41 DB"));
  EXPECT_EQ(unstuff(hex("45 DB 41")).error().code, ErrorCode::kCorrupt);
  EXPECT_FALSE(unstuff(hex("45 DB")));
  // Temperature 25.0 °C: float 00 00 C8 41 (the manual's "00 00 41 C8" is a typo).
  DataMessage t{kTemperature, 1'000'000, {25.0}, {}};
  EXPECT_EQ(encode_binary_data(t), hex("D4 40 42 0F 00 00 00 00 00 00 00 C8 41 0A"));
  auto m = parse_data(hex("D4 40 42 0F 00 00 00 00 00 00 00 C8 41"));
  ASSERT_TRUE(m);
  EXPECT_EQ(m->args, std::vector<double>{25.0});
}

TEST(XImu3Vectors, PingReplySettingReadAndErrorObject) {
  auto ping = parse_response(bytes(R"({"ping":{"interface":"USB","name":"x-IMU3","sn":"01234567"}})"));
  ASSERT_TRUE(ping);
  auto p = parse_ping(*ping);
  ASSERT_TRUE(p);
  EXPECT_EQ(p->interface, "USB");
  EXPECT_EQ(p->name, "x-IMU3");
  EXPECT_EQ(p->serial, "01234567");
  EXPECT_EQ(ping_command(), bytes("{\"ping\":null}\n"));
  EXPECT_EQ(encode_command("accelerometer_offset"), bytes("{\"accelerometer_offset\":null}\n"));
  EXPECT_EQ(encode_command("accelerometer_offset", {0.0, 0.0, 0.0}),
            bytes("{\"accelerometer_offset\":[0.0,0.0,0.0]}\n"));

  auto read = parse_response(bytes(R"({"accelerometer_offset":[0.0,0.0,0.0]})"));
  ASSERT_TRUE(read);
  AccelCalibration cal;
  cal.offset_g = {1, 1, 1};
  ASSERT_TRUE(apply_calibration_response(*read, cal));
  EXPECT_EQ(cal.offset_g, (std::array<double, 3>{0, 0, 0}));
  EXPECT_FALSE(apply_calibration_response({"accelerometer_offset", {1.0, 2.0}, std::nullopt}, cal));
  EXPECT_FALSE(apply_calibration_response({"serial_number", "x", std::nullopt}, cal));
  EXPECT_EQ(apply_calibration_response({"accelerometer_offset", {0.0, 0.0, 0.0}, "Read-only"}, cal).error().code,
            ErrorCode::kNak);

  auto err = parse_response(bytes(R"({"accelerometer_offset":{"error":"Unable to write read-only setting"}})"));
  ASSERT_TRUE(err);
  ASSERT_TRUE(err->error);
  auto nak = match_response(*err, "accelerometer_offset");
  ASSERT_FALSE(nak);
  EXPECT_EQ(nak.error().code, ErrorCode::kNak);
  EXPECT_NE(nak.error().message.find("read-only"), std::string::npos);
  // An error for another key (an earlier, timed-out command) is not this command's refusal,
  // and the echo must match byte-exactly (the device echoes the key as it was sent).
  EXPECT_EQ(match_response(*err, "accelerometer_sensitivity").error().code, ErrorCode::kNotFound);
  auto echo = parse_response(bytes(R"({"Accelerometer Offset":[0.0,0.0,0.0]})"));
  ASSERT_TRUE(echo);
  EXPECT_EQ(match_response(*echo, "accelerometer_offset").error().code, ErrorCode::kNotFound);
  EXPECT_TRUE(match_response(*read, "accelerometer_offset"));
  EXPECT_EQ(parse_response(bytes(R"({"a":1,"b":2})")).error().code, ErrorCode::kProtocol);
  EXPECT_EQ(parse_response(bytes(R"({"a":)")).error().code, ErrorCode::kProtocol);
}

TEST(XImu3Vectors, TheLoggedCommandResponsesParse) {
  std::ifstream in(fixture("Command.json"));
  const auto j = nlohmann::json::parse(in, nullptr, false);
  ASSERT_TRUE(j.is_array());
  ASSERT_EQ(j.size(), 21U);
  for (const auto& r : j) {
    auto parsed = parse_response(bytes(r.dump()));
    ASSERT_TRUE(parsed) << r.dump();
  }
  auto ping = parse_ping(*parse_response(bytes(j[0].dump())));
  ASSERT_TRUE(ping);
  EXPECT_EQ(ping->interface, "UDP");
  EXPECT_EQ(ping->serial, "673B204B");
}

// The whole real recording as ASCII and as binary, with command responses and temperature
// interleaved and a torn message first: every sample comes back.
TEST(XImu3Replay, RealRecordingSurvivesBothEncodings) {
  const auto rows = read_inertial_csv();
  ASSERT_EQ(rows.size(), 362U);
  std::ifstream cin(fixture("Command.json"));
  const auto commands = nlohmann::json::parse(cin, nullptr, false);
  for (bool binary : {false, true}) {
    std::vector<std::uint8_t> stream = bytes("0.0000,0.9981\n");  // the tail of a torn message
    std::size_t stuffed = 0;
    for (std::size_t i = 0; i < rows.size(); ++i) {
      const auto m = binary ? encode_binary_data(from_inertial(rows[i])) : encode_ascii_data(from_inertial(rows[i]));
      for (auto b : m) stuffed += b == kEsc ? 1 : 0;
      stream.insert(stream.end(), m.begin(), m.end());
      if (i % 50 == 0) {
        DataMessage t{kTemperature, rows[i].timestamp_us, {32.25}, {}};
        const auto tm = binary ? encode_binary_data(t) : encode_ascii_data(t);
        stream.insert(stream.end(), tm.begin(), tm.end());
        const std::string resp = commands[(i / 50) % commands.size()].dump() + "\n";
        stream.insert(stream.end(), resp.begin(), resp.end());
      }
    }
    if (binary) {
      EXPECT_GT(stuffed, 0U) << "the real values exercise the byte stuffing";
    }
    for (std::size_t chunk : {std::size_t{1}, std::size_t{61}, std::size_t{4096}}) {
      std::vector<InertialSample> got;
      std::size_t responses = 0, rejected = 0;
      for (const auto& msg : split(stream, chunk)) {
        if (message_kind(msg) == MessageKind::kCommand) {
          responses += parse_response(msg) ? 1 : 0;
          continue;
        }
        auto m = parse_data(msg);
        if (!m) {
          ++rejected;
          continue;
        }
        if (m->id == kInertial) got.push_back(*to_inertial(*m));
      }
      EXPECT_EQ(rejected, 1U) << "only the torn first message";
      EXPECT_EQ(responses, 8U);
      ASSERT_EQ(got.size(), rows.size()) << "binary=" << binary << " chunk=" << chunk;
      for (std::size_t i = 0; i < rows.size(); ++i) {
        EXPECT_EQ(got[i].timestamp_us, rows[i].timestamp_us);
        for (std::size_t a = 0; a < 3; ++a) {
          if (binary) {
            EXPECT_EQ(got[i].accel_g[a], static_cast<double>(static_cast<float>(rows[i].accel_g[a])));
            EXPECT_EQ(got[i].gyro_dps[a], static_cast<double>(static_cast<float>(rows[i].gyro_dps[a])));
          } else {
            EXPECT_NEAR(got[i].accel_g[a], rows[i].accel_g[a], 0.5e-4 + 1e-12);
            EXPECT_NEAR(got[i].gyro_dps[a], rows[i].gyro_dps[a], 0.5e-4 + 1e-12);
          }
        }
      }
    }
  }
}

TEST(XImu3Data, RejectsMalformedMessages) {
  EXPECT_FALSE(parse_data(bytes("I,1000,1,2,3,4,5")));  // 5 args for Inertial
  EXPECT_FALSE(parse_data(bytes("I,-5,1,2,3,4,5,6")));  // negative timestamp
  EXPECT_FALSE(parse_data(bytes("I,1000,1,2,3,4,5,x")));
  EXPECT_FALSE(parse_data(bytes("i,1000,1,2,3,4,5,6")));
  EXPECT_FALSE(parse_data(hex("C9 40 42 0F 00 00 00 00 00 00 00 80 3F")));  // 1 float for Inertial
  EXPECT_FALSE(parse_data(hex("C9 40 42 0F")));
  auto note = parse_data(bytes("N,123,Hello, world"));
  ASSERT_TRUE(note);
  EXPECT_EQ(note->text, "Hello, world");
  auto linear7 = parse_data(bytes("L,5,1,0,0,0,0.1,0.2,0.3"));
  auto linear3 = parse_data(bytes("L,5,0.1,0.2,0.3"));
  EXPECT_TRUE(linear7);
  EXPECT_TRUE(linear3);
  EXPECT_TRUE(parse_data(bytes("Z,5,1,2")));  // unknown id: skipped by callers, not an error
}

TEST(XImu3Splitter, OverrunResetsTheBuffer) {
  std::vector<std::uint8_t> stream(kMaxMessageBytes + 100, 'A');
  const auto good = bytes("T,1,25.0000\n");
  stream.insert(stream.end(), good.begin(), good.end());
  MessageSplitter sp;
  std::vector<std::size_t> sizes;
  sp.feed(stream, [&](std::span<const std::uint8_t> m) { sizes.push_back(m.size()); });
  EXPECT_EQ(sp.stats().overruns, 1U);
  ASSERT_EQ(sizes.size(), 1U);
  EXPECT_EQ(sizes[0], 100U + good.size() - 1);  // the tail after the reset, then the message: rejected as data
}

TEST(XImu3Calibration, UncalibrateInvertsTheDeviceModel) {
  AccelCalibration cal;
  cal.misalignment = {1.0, 0.002, -0.001, 0.0015, 1.0, 0.003, -0.002, 0.001, 1.0};
  cal.sensitivity = {1.01, 0.98, 1.003};
  cal.offset_g = {0.01, -0.02, 0.005};
  const std::array<double, 3> u{0.1, -0.5, 0.98};
  auto back = uncalibrate(calibrate(u, cal), cal);
  ASSERT_TRUE(back);
  for (std::size_t i = 0; i < 3; ++i) EXPECT_NEAR((*back)[i], u[i], 1e-12);
  cal.sensitivity[1] = 0.0;
  EXPECT_EQ(uncalibrate(u, cal).error().code, ErrorCode::kNumerical);
}

TEST(XImu3Probe, PingReplyOrStreamingDataIdentify) {
  Probe ping;
  auto r = ping.feed(bytes("garbage\n{\"ping\":{\"interface\":\"USB\",\"name\":\"x-IMU3\",\"sn\":\"01234567\"}}\n"));
  EXPECT_EQ(r.verdict, ProbeVerdict::kXImu3);
  ASSERT_TRUE(r.ping);
  EXPECT_EQ(r.ping->serial, "01234567");

  Probe data;
  std::vector<std::uint8_t> s = bytes("1,0.0000\n");  // torn
  for (int i = 0; i < 5; ++i) {
    InertialSample x;
    x.timestamp_us = 1000U * static_cast<unsigned>(i);
    x.accel_g = {0, 0, 1};
    auto m = encode_binary_data(from_inertial(x));
    s.insert(s.end(), m.begin(), m.end());
  }
  EXPECT_EQ(data.feed(s).verdict, ProbeVerdict::kXImu3);
}

TEST(XImu3Probe, TextStreamsAndGarbageAreNot) {
  Probe text(1024);
  std::string t;
  while (t.size() < 1100) t += "0.012,-0.004,0.998\n";
  EXPECT_EQ(text.feed(bytes(t)).verdict, ProbeVerdict::kNotXImu3);
  Probe junk(1024);
  std::mt19937 rng(11);
  std::vector<std::uint8_t> g(1100);
  for (auto& b : g) b = static_cast<std::uint8_t>(rng());
  EXPECT_EQ(junk.feed(g).verdict, ProbeVerdict::kNotXImu3);
}

}  // namespace
}  // namespace calib::drivers::ximu3
