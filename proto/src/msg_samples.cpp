// SPDX-License-Identifier: MIT
// Sample batch payload codec (SAMPLES, device → host while streaming).
//
// Layout (little-endian): first_seq u32 | t0_us u64 | period_ns u32 | flags u8 | count u8 |
// then `count` records of: accel x,y,z i32 | gyro x,y,z i32 (kSampleHasGyro) |
// temp_centi_c i16 (kSampleHasTemp). kSampleCalibrated marks accel in µm/s².
// Sample i expands to seq = first_seq + i (mod 2³²), t_us = t0_us + (i·period_ns)/1000.
// The parser rejects unknown flag bits, count 0, a count that cannot fit in a frame, and
// any length other than the exact one the header implies; it never allocates.
#include "byte_io.hpp"
#include "calib/proto/wire.hpp"

namespace calib::proto {
namespace {

constexpr std::size_t kBatchHeaderSize = 18;
constexpr std::uint8_t kKnownSampleFlags = kSampleHasGyro | kSampleHasTemp | kSampleCalibrated;

constexpr std::size_t sample_size(std::uint8_t flags) noexcept {
  return 12 + ((flags & kSampleHasGyro) != 0 ? 12 : 0) + ((flags & kSampleHasTemp) != 0 ? 2 : 0);
}

}  // namespace

std::size_t max_samples_per_batch(std::uint8_t flags) noexcept {
  return std::min(kMaxSamplesPerBatch, (kMaxPayload - kBatchHeaderSize) / sample_size(flags));
}

Result<std::size_t> encode_samples(const SampleBatch& batch, PayloadBuffer& out) {
  if ((batch.flags & ~kKnownSampleFlags) != 0) {
    return fail(ErrorCode::kInvalidArgument, "encode_samples: unknown flag bits");
  }
  if (batch.count == 0 || batch.count > max_samples_per_batch(batch.flags)) {
    return fail(ErrorCode::kInvalidArgument, "encode_samples: count " + std::to_string(batch.count) + " outside 1.." +
                                                 std::to_string(max_samples_per_batch(batch.flags)));
  }
  detail::ByteWriter w(out);
  w.put_u32(batch.first_seq);
  w.put_u64(batch.t0_us);
  w.put_u32(batch.period_ns);
  w.put_u8(batch.flags);
  w.put_u8(batch.count);
  for (std::size_t i = 0; i < batch.count; ++i) {
    const Sample& s = batch.samples[i];
    for (std::int32_t v : s.accel) {
      w.put_i32(v);
    }
    if ((batch.flags & kSampleHasGyro) != 0) {
      for (std::int32_t v : s.gyro) {
        w.put_i32(v);
      }
    }
    if ((batch.flags & kSampleHasTemp) != 0) {
      w.put_i16(s.temp_centi_c);
    }
  }
  return w.size();
}

Result<void> parse_samples(std::span<const std::uint8_t> payload, SampleBatch& batch) {
  if (payload.size() < kBatchHeaderSize) {
    return fail(ErrorCode::kProtocol, "samples: payload shorter than the batch header");
  }
  detail::ByteReader r(payload);
  const std::uint32_t first_seq = r.u32();
  const std::uint64_t t0_us = r.u64();
  const std::uint32_t period_ns = r.u32();
  const std::uint8_t flags = r.u8();
  const std::uint8_t count = r.u8();
  if ((flags & ~kKnownSampleFlags) != 0) {
    return fail(ErrorCode::kProtocol, "samples: unknown flag bits");
  }
  if (count == 0 || count > max_samples_per_batch(flags)) {
    return fail(ErrorCode::kProtocol, "samples: bad sample count");
  }
  if (payload.size() != kBatchHeaderSize + count * sample_size(flags)) {
    return fail(ErrorCode::kProtocol, "samples: length does not match count and flags");
  }
  batch.first_seq = first_seq;
  batch.t0_us = t0_us;
  batch.period_ns = period_ns;
  batch.flags = flags;
  batch.count = count;
  const bool gyro = (flags & kSampleHasGyro) != 0;
  const bool temp = (flags & kSampleHasTemp) != 0;
  for (std::uint32_t i = 0; i < count; ++i) {
    Sample& s = batch.samples[i];
    s.seq = first_seq + i;
    s.t_us = t0_us + (static_cast<std::uint64_t>(i) * period_ns) / 1000U;
    s.flags = flags;
    for (auto& v : s.accel) {
      v = r.i32();
    }
    if (gyro) {
      for (auto& v : s.gyro) {
        v = r.i32();
      }
    } else {
      s.gyro = {};
    }
    s.temp_centi_c = temp ? r.i16() : std::int16_t{0};
  }
  return {};
}

}  // namespace calib::proto
