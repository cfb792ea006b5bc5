// SPDX-License-Identifier: MIT
// A minimal in-test device speaking the calibd wire protocol on one end of a socketpair or
// pty master, so calibd-wire device logic is unit-tested without the mock_device binary.
// It answers GET_INFO (after optional garbage), stream start/stop (emitting sample batches
// from its own thread), set rate/output mode and the calibration sequence, with switches to
// NAK writes, corrupt the staged read-back, skip sequence numbers or stay silent.
#pragma once

#include <poll.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstring>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "calib/proto/wire.hpp"

namespace calib::drivers::testing {

class FakeWirePeer {
 public:
  struct Options {
    std::string serial = "FAKE-0001";
    bool garbage_first = true;
    bool silent = false;                   // never answers (probe timeout)
    bool nak_writes = false;               // CAL_STAGE → NAK kWriteRefused
    bool corrupt_staged = false;           // CAL_READ_STAGED returns a different bias
    std::uint32_t skip_every = 0;          // drop one sample seq every N samples (gap injection)
    bool ignore_first_get_info = false;    // first GET_INFO unanswered: host must retransmit
    bool lose_first_commit_reply = false;  // first CAL_COMMIT executed but its reply lost
    std::uint8_t samples_per_batch = 10;
    int batch_interval_us = 1000;
    int split_pause_us = 0;  // > 0: each frame written in two halves this far apart
  };

  FakeWirePeer(int fd, Options options) : fd_(fd), options_(options) {
    active_.generation = 0;
    thread_ = std::thread([this] { run(); });
  }
  ~FakeWirePeer() { stop(); }

  void stop() {
    stop_ = true;
    if (thread_.joinable()) thread_.join();
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

  std::uint32_t samples_sent() const { return samples_sent_.load(); }
  std::uint32_t samples_skipped() const { return samples_skipped_.load(); }
  std::vector<std::uint16_t> get_info_seqs() const {
    std::lock_guard lock(mutex_);
    return get_info_seqs_;
  }
  int commits() const {
    std::lock_guard lock(mutex_);
    return commits_;
  }
  std::uint32_t active_generation() const {
    std::lock_guard lock(mutex_);
    return active_.generation;
  }

 private:
  void send(proto::MsgType type, std::uint16_t seq, std::span<const std::uint8_t> payload) {
    proto::EncodedFrame frame{};
    auto n = proto::encode_frame(type, seq, payload, frame);
    if (!n) return;
    const std::size_t half = options_.split_pause_us > 0 ? *n / 2 : *n;
    std::size_t done = 0;
    bool paused = false;
    while (done < *n && !stop_) {
      if (!paused && done == half && half < *n) {
        std::this_thread::sleep_for(std::chrono::microseconds(options_.split_pause_us));
        paused = true;
      }
      const ssize_t w = ::write(fd_, frame.data() + done, (done < half ? half : *n) - done);
      if (w > 0) {
        done += static_cast<std::size_t>(w);
      } else {
        pollfd pfd{fd_, POLLOUT, 0};
        ::poll(&pfd, 1, 10);
      }
    }
  }

  void ack(const proto::FrameView& f) {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_ack({f.header.type, f.header.seq}, p);
    send(proto::MsgType::kAck, f.header.seq, std::span(p.data(), n));
  }

  void nak(const proto::FrameView& f, proto::NakCode code) {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_nak({f.header.type, f.header.seq, code}, p);
    send(proto::MsgType::kNak, f.header.seq, std::span(p.data(), n));
  }

  void cal_info(std::uint16_t seq, const proto::CalInfo& info) {
    proto::PayloadBuffer p{};
    const std::size_t n = proto::encode_cal_info(info, p);
    send(proto::MsgType::kCalInfo, seq, std::span(p.data(), n));
  }

  void handle(const proto::FrameView& f) {
    using proto::MsgType;
    std::lock_guard lock(mutex_);
    switch (f.header.type) {
      case MsgType::kGetInfo: {
        get_info_seqs_.push_back(f.header.seq);
        if (options_.ignore_first_get_info && get_info_seqs_.size() == 1) return;
        proto::DeviceInfo info;
        info.vendor = "calibd";
        info.model = "fake";
        info.serial = options_.serial;
        info.firmware = "0.0.1";
        info.range_g = 16;
        info.counts_per_g = 2048.0F;
        info.rates_hz = {100, 1000, 8000};
        info.rate_hz = 1000;
        info.capabilities = proto::kCapFlashCalibration | proto::kCapCalibratedOutput;
        info.flash_slots = 2;
        proto::PayloadBuffer p{};
        const std::size_t n = proto::encode_info(info, p);
        send(MsgType::kInfo, f.header.seq, std::span(p.data(), n));
        return;
      }
      case MsgType::kStreamStart:
        streaming_ = true;
        ack(f);
        return;
      case MsgType::kStreamStop:
        streaming_ = false;
        ack(f);
        return;
      case MsgType::kSetRate:
      case MsgType::kSetOutputMode:
        ack(f);
        return;
      case MsgType::kCalRead: {
        proto::CalInfo info;
        info.has_record = active_.generation != 0;
        info.generation = active_.generation;
        info.active_slot = info.has_record ? 0 : 0xFF;
        info.record = active_;
        cal_info(f.header.seq, info);
        return;
      }
      case MsgType::kCalStage: {
        if (options_.nak_writes) return nak(f, proto::NakCode::kWriteRefused);
        auto rec = proto::parse_cal_record(f.payload);
        if (!rec) return nak(f, proto::NakCode::kRecordInvalid);
        staged_ = *rec;
        has_staged_ = true;
        ack(f);
        return;
      }
      case MsgType::kCalReadStaged: {
        if (!has_staged_) return nak(f, proto::NakCode::kNoStaged);
        proto::CalInfo info;
        info.has_record = true;
        info.generation = staged_.generation;
        info.record = staged_;
        if (options_.corrupt_staged) info.record.bias[1] += 1.0F;
        cal_info(f.header.seq, info);
        return;
      }
      case MsgType::kCalCommit: {
        auto gen = proto::parse_u32(f.payload);
        if (!has_staged_) return nak(f, proto::NakCode::kNoStaged);
        if (!gen || *gen != staged_.generation) return nak(f, proto::NakCode::kGenerationMismatch);
        active_ = staged_;
        has_staged_ = false;
        ++commits_;
        if (options_.lose_first_commit_reply && commits_ == 1) return;
        proto::CalInfo info{0, active_.generation, true, active_};
        cal_info(f.header.seq, info);
        return;
      }
      case MsgType::kCalConfirm: {
        proto::CalInfo info{0, active_.generation, active_.generation != 0, active_};
        cal_info(f.header.seq, info);
        return;
      }
      default:
        nak(f, proto::NakCode::kUnknownType);
        return;
    }
  }

  void emit_batch() {
    proto::SampleBatch batch{};
    batch.period_ns = 1'000'000;
    batch.count = options_.samples_per_batch;
    std::uint32_t first = next_sample_;
    if (options_.skip_every != 0 && (first / options_.skip_every) != ((first + batch.count) / options_.skip_every)) {
      ++first;  // lose one sample
      samples_skipped_.fetch_add(1);
    }
    batch.first_seq = first;
    batch.t0_us = first * 1000ULL;
    for (std::uint8_t i = 0; i < batch.count; ++i) {
      batch.samples[i].accel = {static_cast<std::int32_t>(first + i), -1, 2048};
    }
    next_sample_ = first + batch.count;
    proto::PayloadBuffer p{};
    auto n = proto::encode_samples(batch, p);
    if (!n) return;
    send(proto::MsgType::kSamples, frame_seq_++, std::span(p.data(), *n));
    samples_sent_.fetch_add(batch.count);
  }

  void run() {
    if (options_.garbage_first) {
      const std::uint8_t junk[] = {0x13, 0x37, 0xFF, 0x00, 0x42, 0x42, 0x00};
      [[maybe_unused]] auto w = ::write(fd_, junk, sizeof junk);
    }
    proto::FrameDecoder decoder;
    std::array<std::uint8_t, 1024> buf{};
    while (!stop_) {
      pollfd pfd{fd_, POLLIN, 0};
      const int r = ::poll(&pfd, 1, streaming_ ? 0 : 5);
      if (r > 0 && (pfd.revents & POLLIN) != 0) {
        const ssize_t n = ::read(fd_, buf.data(), buf.size());
        if (n <= 0) return;
        if (!options_.silent) {
          decoder.feed(std::span<const std::uint8_t>(buf.data(), static_cast<std::size_t>(n)),
                       [this](const proto::FrameView& f) { handle(f); });
        }
      } else if (r > 0) {
        return;  // hang-up
      }
      if (streaming_) {
        emit_batch();
        std::this_thread::sleep_for(std::chrono::microseconds(options_.batch_interval_us));
      }
    }
  }

  int fd_;
  Options options_;
  std::thread thread_;
  std::atomic<bool> stop_{false};
  std::atomic<bool> streaming_{false};
  mutable std::mutex mutex_;
  cal_record active_{};
  cal_record staged_{};
  bool has_staged_ = false;
  std::vector<std::uint16_t> get_info_seqs_;
  int commits_ = 0;
  std::uint32_t next_sample_ = 0;
  std::uint16_t frame_seq_ = 0;
  std::atomic<std::uint32_t> samples_sent_{0};
  std::atomic<std::uint32_t> samples_skipped_{0};
};

}  // namespace calib::drivers::testing
