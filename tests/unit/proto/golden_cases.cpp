// SPDX-License-Identifier: MIT
// Values and descriptions of the golden frames (see golden_cases.hpp).
#include "golden_cases.hpp"

#include <cstdio>

namespace calib::proto::golden {
namespace {

std::vector<std::uint8_t> bytes(const PayloadBuffer& buf, std::size_t n) {
  return {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)};
}

std::string fmt_float(float v) {
  char b[48];
  std::snprintf(b, sizeof b, "%.9g", static_cast<double>(v));
  return b;
}

std::vector<std::string> describe_record(const cal_record& r, const std::string& indent) {
  std::vector<std::string> out;
  out.push_back(indent + "magic = 0x424C4143 (\"CALB\"), format_version = 1");
  out.push_back(indent + "generation = " + std::to_string(r.generation) + ", model_id = " + std::to_string(r.model_id) +
                ", flags = " + std::to_string(r.flags));
  std::string m = indent + "matrix (row-major, m/s² per count) =";
  for (float v : r.matrix) m += " " + fmt_float(v);
  out.push_back(m);
  std::string b = indent + "bias (counts) =";
  for (float v : r.bias) b += " " + fmt_float(v);
  out.push_back(b);
  out.push_back(indent + "quadratic = 0 0 0, bias_tc = 0 0 0, scale_tc = 0 0 0");
  out.push_back(indent + "ref_temp_c = " + fmt_float(r.ref_temp_c) + ", g_mps2 = " + fmt_float(r.g_mps2) +
                ", calibrated_unix_s = " + std::to_string(r.calibrated_unix_s));
  out.push_back(indent + "crc32c over bytes 0..123 in the last 4 bytes");
  return out;
}

std::vector<std::string> describe_batch(const SampleBatch& b) {
  std::vector<std::string> out;
  out.push_back("first_seq = " + std::to_string(b.first_seq) + ", t0_us = " + std::to_string(b.t0_us) +
                ", period_ns = " + std::to_string(b.period_ns) + ", flags = " + std::to_string(b.flags) +
                ", count = " + std::to_string(b.count));
  for (std::size_t i = 0; i < b.count; ++i) {
    const Sample& s = b.samples[i];
    std::string line = "sample " + std::to_string(i) + ": accel = " + std::to_string(s.accel[0]) + " " +
                       std::to_string(s.accel[1]) + " " + std::to_string(s.accel[2]);
    if ((b.flags & kSampleHasGyro) != 0) {
      line +=
          ", gyro = " + std::to_string(s.gyro[0]) + " " + std::to_string(s.gyro[1]) + " " + std::to_string(s.gyro[2]);
    }
    if ((b.flags & kSampleHasTemp) != 0) {
      line += ", temp_centi_c = " + std::to_string(s.temp_centi_c);
    }
    out.push_back(line + "  (seq " + std::to_string(b.first_seq + i) + ", t_us " +
                  std::to_string(b.t0_us + (i * std::uint64_t{b.period_ns}) / 1000) + ")");
  }
  return out;
}

Case empty_request(std::string name, MsgType type, std::uint16_t seq, std::string reply) {
  return Case{std::move(name), type, seq, "host → device", {"empty payload; answered by " + std::move(reply)}, {}};
}

}  // namespace

DeviceInfo info() {
  DeviceInfo d;
  d.vendor = "calibd";
  d.model = "MOCK-IMU-1";
  d.serial = "MK0000000007";
  d.firmware = "1.0.0";
  d.protocol_version = kProtocolVersion;
  d.range_g = 16;
  d.counts_per_g = 2048.0F;
  d.rates_hz = {100, 200, 400, 800, 1000, 2000, 4000, 8000};
  d.rate_hz = 1000;
  d.capabilities = kCapGyro | kCapTemperature | kCapCalibratedOutput | kCapFlashCalibration;
  d.flash_slots = 2;
  return d;
}

SampleBatch samples_accel() {
  SampleBatch b;
  b.first_seq = 1000;
  b.t0_us = 1234567;
  b.period_ns = 1000000;
  b.flags = 0;
  b.count = 4;
  const std::int32_t accel[4][3] = {{12, -30, 2049}, {10, -31, 2047}, {-3, 0, 2050}, {255, -256, 65536}};
  for (std::size_t i = 0; i < b.count; ++i) {
    Sample& s = b.samples[i];
    s.seq = b.first_seq + static_cast<std::uint32_t>(i);
    s.t_us = b.t0_us + i * 1000;
    s.accel = {accel[i][0], accel[i][1], accel[i][2]};
    s.flags = b.flags;
  }
  return b;
}

SampleBatch samples_gyro_temp() {
  SampleBatch b;
  b.first_seq = 0xFFFFFFFF;  // the second sample wraps to seq 0
  b.t0_us = 9000000000ULL;
  b.period_ns = 125000;  // 8 kHz
  b.flags = kSampleHasGyro | kSampleHasTemp;
  b.count = 2;
  b.samples[0] = Sample{0xFFFFFFFF, 9000000000ULL, {-2048, 1, 0}, {5, -6, 7}, 2512, b.flags};
  b.samples[1] = Sample{0, 9000000125ULL, {-2047, 2, -1}, {-32768, 32767, 0}, -1005, b.flags};
  return b;
}

cal_record record() {
  cal_record r{};
  r.generation = 3;
  r.model_id = CAL_MODEL_M9;
  r.flags = 0;
  const float k[9] = {0.0047884F, 0.0F, 0.0F, 0.0000123F, 0.0048012F, 0.0F, -0.0000211F, 0.0000087F, 0.0047650F};
  for (int i = 0; i < 9; ++i) r.matrix[i] = k[i];
  r.bias[0] = 12.5F;
  r.bias[1] = -30.25F;
  r.bias[2] = 3.0F;
  r.ref_temp_c = 25.0F;
  r.g_mps2 = 9.80665F;
  r.calibrated_unix_s = 1765500000ULL;
  return r;
}

CalInfo cal_info() {
  CalInfo c;
  c.active_slot = 1;
  c.generation = 3;
  c.has_record = true;
  c.record = record();
  return c;
}

CalInfo cal_info_empty() {
  return CalInfo{};
}

Ack ack() {
  return Ack{MsgType::kStreamStart, 5};
}

Nak nak() {
  return Nak{MsgType::kCalCommit, 9, NakCode::kGenerationMismatch};
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  PayloadBuffer buf{};

  cases.push_back(empty_request("get_info", MsgType::kGetInfo, 1, "INFO"));
  {
    const DeviceInfo d = info();
    std::size_t n = encode_info(d, buf);
    std::string rates;
    for (auto r : d.rates_hz) rates += " " + std::to_string(r);
    cases.push_back(Case{"info",
                         MsgType::kInfo,
                         1,
                         "device → host",
                         {"vendor = \"" + d.vendor + "\", model = \"" + d.model + "\", serial = \"" + d.serial +
                              "\", firmware = \"" + d.firmware + "\" (char[24] each, NUL-padded)",
                          "protocol_version = 1, flash_slots = 2, range_g = 16, counts_per_g = 2048.0",
                          "rate_hz = 1000, capabilities = 0x000f (gyro, temperature, calibrated output, flash)",
                          "n_rates = 8, reserved = 0, rates_hz =" + rates},
                         bytes(buf, n)});
  }
  cases.push_back(Case{"set_rate",
                       MsgType::kSetRate,
                       2,
                       "host → device",
                       {"rate_hz = " + std::to_string(kRateHz) + " (u32); answered by ACK or NAK bad_value"},
                       bytes(buf, encode_u32(kRateHz, buf))});
  cases.push_back(empty_request("stream_start", MsgType::kStreamStart, 5, "ACK, then SAMPLES frames"));
  cases.push_back(empty_request("stream_stop", MsgType::kStreamStop, 6, "ACK"));
  cases.push_back(Case{"set_output_mode",
                       MsgType::kSetOutputMode,
                       7,
                       "host → device",
                       {"mode = 1 (calibrated: accel in µm/s² through the active record); answered by ACK"},
                       bytes(buf, encode_output_mode(OutputMode::kCalibrated, buf))});
  cases.push_back(empty_request("reboot", MsgType::kReboot, 8, "ACK, then the device restarts as at power-on"));
  {
    const SampleBatch b = samples_accel();
    cases.push_back(Case{"samples", MsgType::kSamples, 0x1234, "device → host", describe_batch(b),
                         bytes(buf, *encode_samples(b, buf))});
  }
  {
    const SampleBatch b = samples_gyro_temp();
    cases.push_back(Case{"samples_gyro_temp", MsgType::kSamples, 0xFFFF, "device → host", describe_batch(b),
                         bytes(buf, *encode_samples(b, buf))});
  }
  cases.push_back(empty_request("cal_read", MsgType::kCalRead, 10, "CAL_INFO for the active record"));
  {
    std::vector<std::string> f = {"active_slot = 1, flags = 0x01 (record follows), reserved = 0, generation = 3",
                                  "record (128 bytes):"};
    for (auto& l : describe_record(record(), "  ")) f.push_back(l);
    cases.push_back(
        Case{"cal_info", MsgType::kCalInfo, 10, "device → host", f, bytes(buf, encode_cal_info(cal_info(), buf))});
  }
  cases.push_back(Case{"cal_info_empty",
                       MsgType::kCalInfo,
                       11,
                       "device → host",
                       {"active_slot = 0xff (none), flags = 0 (no record), reserved = 0, "
                        "generation = 0 (factory state)"},
                       bytes(buf, encode_cal_info(cal_info_empty(), buf))});
  {
    cal_record staged = record();
    staged.generation = kCommitGeneration;
    std::vector<std::string> f = {"the 128-byte record to stage (held in device RAM); answered by ACK:"};
    for (auto& l : describe_record(staged, "  ")) f.push_back(l);
    cases.push_back(
        Case{"cal_stage", MsgType::kCalStage, 12, "host → device", f, bytes(buf, encode_cal_record(staged, buf))});
  }
  cases.push_back(empty_request("cal_read_staged", MsgType::kCalReadStaged, 13,
                                "CAL_INFO of the staged record (active_slot = the slot a commit "
                                "would write), or NAK no_staged"));
  cases.push_back(Case{"cal_commit",
                       MsgType::kCalCommit,
                       14,
                       "host → device",
                       {"generation = " + std::to_string(kCommitGeneration) +
                        " (u32, must equal the staged record's); answered by CAL_INFO of the new active record"},
                       bytes(buf, encode_u32(kCommitGeneration, buf))});
  cases.push_back(Case{"cal_confirm",
                       MsgType::kCalConfirm,
                       15,
                       "host → device",
                       {"generation = " + std::to_string(kCommitGeneration) +
                        " (u32); the device reloads flash as at boot and answers CAL_INFO"},
                       bytes(buf, encode_u32(kCommitGeneration, buf))});
  cases.push_back(Case{"ack",
                       MsgType::kAck,
                       5,
                       "device → host",
                       {"acked_type = 0x04 (STREAM_START), acked_seq = 5"},
                       bytes(buf, encode_ack(ack(), buf))});
  cases.push_back(Case{"nak",
                       MsgType::kNak,
                       9,
                       "device → host",
                       {"refused_type = 0x24 (CAL_COMMIT), refused_seq = 9, code = 10 (generation_mismatch)"},
                       bytes(buf, encode_nak(nak(), buf))});
  return cases;
}

}  // namespace calib::proto::golden
