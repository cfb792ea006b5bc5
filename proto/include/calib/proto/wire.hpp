// SPDX-License-Identifier: MIT
// The calibd device wire protocol, version 1 (spec: proto/wire/README.md).
//
// Frame on the wire:  COBS( header | payload | crc32c ) 0x00
//   header = version u8 | type u8 | seq u16 LE;  crc32c LE over header+payload.
// This header declares the message structs and the pure encode/parse functions shared
// by the device side (mock_device, firmware) and the host side (drivers, daemon).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <cstring>
#include <span>
#include <string>
#include <vector>

#include "calib/proto/cal_record.h"
#include "calib/result.hpp"

namespace calib::proto {

inline constexpr std::uint8_t kProtocolVersion = 1;
inline constexpr std::size_t kMaxEncodedFrame = 512;  // COBS bytes including the 0x00 delimiter
inline constexpr std::size_t kHeaderSize = 4;
inline constexpr std::size_t kCrcSize = 4;
inline constexpr std::size_t kMaxDecodedFrame = 506;  // header + payload + crc; COBS(506)+1 <= 512
inline constexpr std::size_t kMaxPayload = kMaxDecodedFrame - kHeaderSize - kCrcSize;  // 498

// Append-only. Host→device requests are answered by the listed reply or by kNak.
enum class MsgType : std::uint8_t {
  kGetInfo = 0x01,  // → kInfo
  kInfo = 0x02,
  kSetRate = 0x03,        // u32 rate_hz → kAck
  kStreamStart = 0x04,    // → kAck, then kSamples frames
  kStreamStop = 0x05,     // → kAck
  kSetOutputMode = 0x06,  // u8 OutputMode → kAck
  kReboot = 0x07,         // → kAck, then the device reloads flash as at power-on
  kSamples = 0x10,        // device → host, unsolicited while streaming
  kCalRead = 0x20,        // → kCalInfo (active record)
  kCalInfo = 0x21,
  kCalStage = 0x22,       // record bytes → kAck (held in device RAM, not yet in flash)
  kCalReadStaged = 0x23,  // → kCalInfo describing the staged record
  kCalCommit = 0x24,      // u32 generation → kCalInfo (power-loss-safe two-slot update done)
  kCalConfirm = 0x25,     // u32 generation → kCalInfo after reloading flash as at boot
  kCalRevert = 0x26,      // u32 active generation → kCalInfo: that record dropped, the previous one (or none) active
  kAck = 0x7E,
  kNak = 0x7F,
};

// Append-only NAK reasons.
enum class NakCode : std::uint16_t {
  kUnknownType = 1,
  kBadLength = 2,
  kBadValue = 3,
  kUnsupported = 4,
  kBusy = 5,
  kNoStaged = 6,
  kRecordInvalid = 7,
  kFlashError = 8,
  kWriteRefused = 9,
  kGenerationMismatch = 10,
  kVersion = 11,
};

enum class OutputMode : std::uint8_t { kRaw = 0, kCalibrated = 1 };

// Capability bits in DeviceInfo::capabilities.
inline constexpr std::uint16_t kCapGyro = 0x0001;
inline constexpr std::uint16_t kCapTemperature = 0x0002;
inline constexpr std::uint16_t kCapCalibratedOutput = 0x0004;
inline constexpr std::uint16_t kCapFlashCalibration = 0x0008;

inline constexpr std::size_t kMaxRates = 16;
inline constexpr std::size_t kInfoStringSize = 24;  // fixed-width, NUL-padded on the wire

struct DeviceInfo {
  std::string vendor;
  std::string model;
  std::string serial;
  std::string firmware;
  std::uint8_t protocol_version = kProtocolVersion;
  std::uint16_t range_g = 0;            // full scale, ±g
  float counts_per_g = 0.0F;            // nominal sensitivity
  std::vector<std::uint32_t> rates_hz;  // available output data rates, ≤ kMaxRates
  std::uint32_t rate_hz = 0;            // current output data rate
  std::uint16_t capabilities = 0;       // kCap* bits
  std::uint8_t flash_slots = 0;         // calibration slots in flash (2 for the reference design)
  bool operator==(const DeviceInfo&) const = default;
};

// Sample flags in SampleBatch::flags.
inline constexpr std::uint8_t kSampleHasGyro = 0x01;
inline constexpr std::uint8_t kSampleHasTemp = 0x02;
inline constexpr std::uint8_t kSampleCalibrated = 0x04;  // accel in µm/s² instead of counts

struct Sample {
  std::uint32_t seq = 0;                // per-device sample sequence number (wraps at 2^32)
  std::uint64_t t_us = 0;               // device timestamp, µs since power-on
  std::array<std::int32_t, 3> accel{};  // raw counts, or µm/s² when calibrated
  std::array<std::int32_t, 3> gyro{};   // raw counts (valid with kSampleHasGyro)
  std::int16_t temp_centi_c = 0;        // 0.01 °C (valid with kSampleHasTemp)
  std::uint8_t flags = 0;
  bool operator==(const Sample&) const = default;
};

inline constexpr std::size_t kMaxSamplesPerBatch = 40;  // accel-only; fewer fit with gyro/temp

// Sample i of the batch has seq = first_seq + i and
// t_us = t0_us + (i * period_ns) / 1000.
struct SampleBatch {
  std::uint32_t first_seq = 0;
  std::uint64_t t0_us = 0;
  std::uint32_t period_ns = 0;
  std::uint8_t flags = 0;
  std::uint8_t count = 0;
  std::array<Sample, kMaxSamplesPerBatch> samples{};  // first `count` valid, fully expanded
};

// Largest number of samples a batch with these flags can carry within kMaxPayload.
std::size_t max_samples_per_batch(std::uint8_t flags) noexcept;

struct CalInfo {
  std::uint8_t active_slot = 0xFF;  // 0xFF: no valid record (factory state)
  std::uint32_t generation = 0;     // 0 when none
  bool has_record = false;
  cal_record record{};
};

struct Ack {
  MsgType acked_type{};
  std::uint16_t acked_seq = 0;
};

struct Nak {
  MsgType refused_type{};
  std::uint16_t refused_seq = 0;
  NakCode code{};
};

struct FrameHeader {
  std::uint8_t version = kProtocolVersion;
  MsgType type{};
  std::uint16_t seq = 0;
};

// A decoded, CRC-checked frame. `payload` points into the decoder's buffer and is
// valid until the next call to the decoder.
struct FrameView {
  FrameHeader header;
  std::span<const std::uint8_t> payload;
};

using PayloadBuffer = std::array<std::uint8_t, kMaxPayload>;
using EncodedFrame = std::array<std::uint8_t, kMaxEncodedFrame>;

// ---- framing -------------------------------------------------------------------------

// Builds header+payload+CRC, COBS-encodes it and appends the 0x00 delimiter.
// Returns the number of bytes written to `out`, or an error if the payload is too long.
Result<std::size_t> encode_frame(MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload,
                                 std::span<std::uint8_t> out);

// Streaming decoder. Feed it any chunk of bytes; it calls `on_frame` for every intact
// frame and counts what it had to discard. It never allocates after construction and
// resynchronises on the next 0x00 after garbage, a torn frame or a bad CRC.
struct DecoderStats {
  std::uint64_t frames_ok = 0;
  std::uint64_t frames_rejected = 0;  // CRC, COBS, length or version failures
  std::uint64_t bytes_discarded = 0;  // bytes that belonged to no intact frame
  std::uint64_t oversize = 0;         // frames longer than kMaxEncodedFrame
};

class FrameDecoder {
 public:
  // Invokes sink(const FrameView&) for each good frame in `bytes`.
  // Scans for delimiters with memchr and copies whole runs, so the cost per byte is close
  // to that of memchr + memcpy; bytes beyond kMaxEncodedFrame are counted, not stored.
  template <typename Sink>
  void feed(std::span<const std::uint8_t> bytes, Sink&& sink) {
    const std::uint8_t* p = bytes.data();
    const std::uint8_t* const end = p + bytes.size();
    while (p != end) {
      const auto* zero = static_cast<const std::uint8_t*>(std::memchr(p, 0, static_cast<std::size_t>(end - p)));
      const std::uint8_t* const stop = zero != nullptr ? zero : end;
      append(p, static_cast<std::size_t>(stop - p));
      if (zero == nullptr) {
        return;
      }
      p = zero + 1;
      FrameView view;
      if (finish_frame(view)) {
        sink(static_cast<const FrameView&>(view));
      }
    }
  }
  const DecoderStats& stats() const noexcept { return stats_; }
  void reset() noexcept { len_ = 0; }

 private:
  // Decodes the buffered COBS bytes in place; true when they form a valid frame.
  bool finish_frame(FrameView& view) noexcept;

  // Buffers a run of non-zero bytes; what does not fit is only counted (oversize frame).
  void append(const std::uint8_t* p, std::size_t n) noexcept {
    if (len_ < buf_.size()) {
      const std::size_t room = buf_.size() - len_;
      std::memcpy(buf_.data() + len_, p, n < room ? n : room);
    }
    len_ += n;
  }

  std::array<std::uint8_t, kMaxEncodedFrame> buf_{};
  std::size_t len_ = 0;
  DecoderStats stats_{};
};

// ---- message payloads (encode returns bytes written into the buffer) ----------------

std::size_t encode_info(const DeviceInfo& info, PayloadBuffer& out);
Result<DeviceInfo> parse_info(std::span<const std::uint8_t> payload);

std::size_t encode_u32(std::uint32_t value, PayloadBuffer& out);  // kSetRate, kCalCommit, kCalConfirm, kCalRevert
Result<std::uint32_t> parse_u32(std::span<const std::uint8_t> payload);

std::size_t encode_output_mode(OutputMode mode, PayloadBuffer& out);
Result<OutputMode> parse_output_mode(std::span<const std::uint8_t> payload);

// Encodes batch.samples[0..count) (their seq/t_us are implied by the batch header).
Result<std::size_t> encode_samples(const SampleBatch& batch, PayloadBuffer& out);
// Parses into `batch`, expanding seq and t_us for every sample. No allocation.
Result<void> parse_samples(std::span<const std::uint8_t> payload, SampleBatch& batch);

std::size_t encode_cal_record(const cal_record& rec, PayloadBuffer& out);  // kCalStage
Result<cal_record> parse_cal_record(std::span<const std::uint8_t> payload);

std::size_t encode_cal_info(const CalInfo& info, PayloadBuffer& out);
Result<CalInfo> parse_cal_info(std::span<const std::uint8_t> payload);

std::size_t encode_ack(const Ack& ack, PayloadBuffer& out);
Result<Ack> parse_ack(std::span<const std::uint8_t> payload);

std::size_t encode_nak(const Nak& nak, PayloadBuffer& out);
Result<Nak> parse_nak(std::span<const std::uint8_t> payload);

std::string_view msg_type_name(MsgType type) noexcept;
std::string_view nak_code_name(NakCode code) noexcept;

}  // namespace calib::proto
