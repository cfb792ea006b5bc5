// SPDX-License-Identifier: MIT
// Random realistic frames for the decoder tests (see frame_gen.hpp).
#include "frame_gen.hpp"

#include "golden_cases.hpp"

namespace calib::proto::testing {
namespace {

GenFrame finish(MsgType type, std::uint16_t seq, std::vector<std::uint8_t> payload) {
  GenFrame f{type, seq, std::move(payload), {}};
  EncodedFrame buf{};
  auto n = encode_frame(type, seq, f.payload, buf);
  f.encoded.assign(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n.value()));
  return f;
}

}  // namespace

GenFrame make_samples_frame(std::mt19937_64& rng, std::uint16_t seq, std::uint32_t first_seq, std::uint8_t flags,
                            std::size_t count) {
  SampleBatch b;
  b.first_seq = first_seq;
  b.t0_us = first_seq * 125ULL;
  b.period_ns = 125000;
  b.flags = flags;
  b.count = static_cast<std::uint8_t>(count);
  std::normal_distribution<double> noise(0.0, 3.0);
  for (std::size_t i = 0; i < count; ++i) {
    Sample& s = b.samples[i];
    s.accel = {static_cast<std::int32_t>(25 + noise(rng)), static_cast<std::int32_t>(-40 + noise(rng)),
               static_cast<std::int32_t>(2048 + noise(rng))};
    s.gyro = {static_cast<std::int32_t>(noise(rng)), static_cast<std::int32_t>(noise(rng)),
              static_cast<std::int32_t>(noise(rng))};
    s.temp_centi_c = static_cast<std::int16_t>(2500 + noise(rng));
  }
  PayloadBuffer buf{};
  const std::size_t n = encode_samples(b, buf).value();
  return finish(MsgType::kSamples, seq, {buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n)});
}

GenFrame make_random_frame(std::mt19937_64& rng, std::uint16_t seq) {
  const unsigned kind = rng() % 10;
  PayloadBuffer buf{};
  auto take = [&](std::size_t n) {
    return std::vector<std::uint8_t>(buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
  };
  if (kind < 8) {
    const std::uint8_t flags = static_cast<std::uint8_t>(rng() % 4);
    const std::size_t count = 1 + rng() % max_samples_per_batch(flags);
    return make_samples_frame(rng, seq, static_cast<std::uint32_t>(rng()), flags, count);
  }
  switch (rng() % 5) {
    case 0: {
      DeviceInfo d = golden::info();
      d.serial = "SN" + std::to_string(rng() % 1000000);
      return finish(MsgType::kInfo, seq, take(encode_info(d, buf)));
    }
    case 1: {
      CalInfo c = golden::cal_info();
      c.generation = c.record.generation = static_cast<std::uint32_t>(rng());
      return finish(MsgType::kCalInfo, seq, take(encode_cal_info(c, buf)));
    }
    case 2:
      return finish(MsgType::kAck, seq,
                    take(encode_ack(Ack{MsgType::kSetRate, static_cast<std::uint16_t>(rng())}, buf)));
    case 3:
      return finish(
          MsgType::kNak, seq,
          take(encode_nak(Nak{MsgType::kCalStage, static_cast<std::uint16_t>(rng()), NakCode::kRecordInvalid}, buf)));
    default:
      return finish(MsgType::kGetInfo, seq, {});
  }
}

}  // namespace calib::proto::testing
