// SPDX-License-Identifier: MIT
// The reader's pacing between drains (common/drain_pacer.hpp): the pause rule itself on
// simulated streams (no clock), and the real reader thread on a pty with a stream far busier
// than 8 kHz calibd-wire: every byte arrives once and in order across paused drains, a wire
// frame torn across two drains still decodes, and an unplug or a stop during a pause is
// still seen.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <thread>
#include <utility>
#include <vector>

#include "calib/drivers/streaming_device.hpp"
#include "calib/drivers/wire_device.hpp"
#include "common/drain_pacer.hpp"
#include "fake_wire_peer.hpp"
#include "test_util.hpp"
#include "transport/fd_io.hpp"

namespace calib::drivers {
namespace {

// N_TTY's read buffer, the smallest kernel buffer between a serial device and read().
constexpr double kTtyBufferBytes = 4096.0;

// A stream at a steady byte rate read through a DrainPacer: each cycle is the last pause
// plus drain_us of work, and the next drain finds rate × cycle bytes.
struct PacedStream {
  DrainPacer pacer;
  std::uint64_t now_us = 1'000'000;
  std::uint64_t pause_us = 4000;  // the first cycle: one 8 kHz wire frame interval
  static constexpr std::uint64_t kDrainUs = 100;

  // The bytes each of `drains` drains finds at bytes_per_s.
  std::vector<double> run(double bytes_per_s, int drains) {
    std::vector<double> found;
    for (int i = 0; i < drains; ++i) {
      const std::uint64_t cycle = pause_us + kDrainUs;
      now_us += cycle;
      const double bytes = bytes_per_s * static_cast<double>(cycle) * 1e-6;
      found.push_back(bytes);
      pause_us = pacer.after_drain(static_cast<std::size_t>(bytes), now_us, true);
      EXPECT_LE(pause_us, DrainPacer::kMaxPauseUs);
    }
    return found;
  }
};

constexpr double kHalfTty = kTtyBufferBytes / 2 * 1.1;  // the budget plus one drain's work

TEST(DrainPacer, BusyStreamsFindAboutHalfTheTtyBufferPerDrain) {
  // 8 kHz calibd-wire accel-only (≈ 106 kB/s), with gyro and temperature (≈ 230 kB/s),
  // 921600 baud flat out (92 kB/s), and a 1 MB/s stream.
  for (const double rate : {106'000.0, 230'000.0, 92'160.0, 1'000'000.0}) {
    PacedStream stream;
    const auto found = stream.run(rate, 50);
    for (std::size_t i = 2; i < found.size(); ++i) {
      EXPECT_LE(found[i], kHalfTty) << rate << " B/s, drain " << i;
      // Paced at all: a drain finds a quarter of the tty buffer, or 90 % of the longest pause.
      EXPECT_GE(found[i], std::min(kTtyBufferBytes / 4, rate * 0.02 * 0.9)) << rate << " B/s, drain " << i;
    }
  }
}

TEST(DrainPacer, QuietLinesAndDetachedStreamsAreNeverPaused) {
  DrainPacer quiet;
  std::uint64_t now = 1'000'000;
  for (int i = 0; i < 20; ++i) {  // a 60-byte reply every 10 ms: 6 kB/s
    now += 10'000;
    EXPECT_EQ(quiet.after_drain(60, now, true), 0U);
  }
  DrainPacer detached;
  now = 1'000'000;
  for (int i = 0; i < 20; ++i) {  // busy, but no ring attached (probe, request/reply)
    now += 1'000;
    EXPECT_EQ(detached.after_drain(1000, now, false), 0U);
  }
  DrainPacer first;
  EXPECT_EQ(first.after_drain(4000, 5, true), 0U);  // no rate from a single drain
  EXPECT_EQ(first.after_drain(0, 4005, true), 0U);  // a wake-up that read nothing
}

TEST(DrainPacer, AFourfoldRateStepOvershootsOneDrainThenThePauseShrinks) {
  PacedStream stream;
  stream.run(100'000.0, 20);
  ASSERT_GT(stream.pause_us, 15'000U);
  const auto after = stream.run(400'000.0, 10);
  EXPECT_LE(after[0], 4 * kHalfTty);  // the pause was set for the old rate
  for (std::size_t i = 1; i < after.size(); ++i) EXPECT_LE(after[i], kHalfTty) << i;
}

// A device of no family: collects every byte the reader hands over and pushes one sample per
// 4-byte little-endian counter, so the ring sees a gap or a repeat at once.
class CountingDevice final : public StreamingDevice {
 public:
  explicit CountingDevice(std::unique_ptr<Transport> t) : StreamingDevice(std::move(t), "test-counting") {
    caps_.counts_per_g = 1000.0;
  }
  ~CountingDevice() override { stop_reader(); }
  Result<void> start() { return start_reader(); }
  std::size_t reads() const { return reads_.load(); }
  using StreamingDevice::gone_reason;

 private:
  void on_bytes(std::span<const std::uint8_t> bytes) override {
    reads_.fetch_add(1);
    for (std::uint8_t b : bytes) {
      word_[filled_++] = b;
      if (filled_ < word_.size()) continue;
      filled_ = 0;
      Sample s{};
      std::memcpy(&s.seq, word_.data(), sizeof s.seq);
      push_sample(s);
    }
  }
  std::array<std::uint8_t, 4> word_{};
  std::size_t filled_ = 0;
  std::atomic<std::size_t> reads_{0};
};

// Writes counters 0, 1, 2, … to the pty master: `per_write` of them every millisecond
// (400 B per write at 100: 400 kB/s, four times 8 kHz calibd-wire), blocking on POLLOUT
// when the pty is full, as a device would be flow-controlled. With close_after, it owns the
// fd and closes it (an unplug) once that many counters are out.
class CounterWriter {
 public:
  CounterWriter(int fd, std::uint32_t per_write, std::uint32_t close_after = 0)
      : fd_(fd), per_write_(per_write), close_after_(close_after), thread_([this] { run(); }) {}
  ~CounterWriter() { finish(); }
  void finish() {
    stop_.store(true);
    if (thread_.joinable()) thread_.join();
  }
  std::uint32_t sent() const { return next_.load(); }
  std::size_t writes() const { return writes_.load(); }

 private:
  void run() {
    std::vector<std::uint8_t> bytes;
    while (!stop_.load()) {
      bytes.clear();
      for (std::uint32_t i = 0; i < per_write_; ++i) {
        const std::uint32_t v = next_.load() + i;
        const auto* p = reinterpret_cast<const std::uint8_t*>(&v);
        bytes.insert(bytes.end(), p, p + sizeof v);
      }
      if (!detail::fd_write_all(fd_, bytes, 1000, "counter writer")) return;
      next_.fetch_add(per_write_);
      writes_.fetch_add(1);
      if (close_after_ != 0 && next_.load() >= close_after_) {
        ::close(fd_);
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  }
  int fd_;
  std::uint32_t per_write_;
  std::uint32_t close_after_;
  std::atomic<bool> stop_{false};
  std::atomic<std::uint32_t> next_{0};
  std::atomic<std::size_t> writes_{0};
  std::thread thread_;
};

std::size_t pop_all(SampleRing& ring, std::vector<Sample>& out) {
  std::array<Sample, 512> buf{};
  std::size_t total = 0;
  while (const std::size_t n = ring.pop_bulk(buf)) {
    out.insert(out.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
    total += n;
  }
  return total;
}

// A CountingDevice on a fresh pty, streaming into its own ring once start() succeeded.
struct CountingPty {
  testing::Pty pty;
  SampleRing ring{1 << 16};
  std::unique_ptr<CountingDevice> dev = std::make_unique<CountingDevice>(make_serial_transport(pty.slave_path));
  bool start() { return dev->start() && dev->start_stream(ring); }
};

TEST(PacedReader, EveryByteOfABusyPtyStreamArrivesOnceAndInOrder) {
  CountingPty line;
  ASSERT_TRUE(line.start());
  CountingDevice& dev = *line.dev;
  SampleRing& ring = line.ring;
  std::vector<Sample> got;
  {
    CounterWriter writer(line.pty.master, 100);
    while (writer.sent() < 100'000) {
      pop_all(ring, got);
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    writer.finish();
    const std::uint32_t sent = writer.sent();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
    while (got.size() < sent && std::chrono::steady_clock::now() < deadline) {
      if (pop_all(ring, got) == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    ASSERT_EQ(got.size(), sent);
    // Paced: far fewer reads than writes (unpaced, about one read per write).
    EXPECT_LT(dev.reads(), writer.writes() / 2) << dev.reads() << " reads for " << writer.writes() << " writes";
  }
  for (std::size_t i = 0; i < got.size(); ++i) ASSERT_EQ(got[i].seq, i);
  const StreamStats s = dev.stats();
  EXPECT_EQ(s.sequence_gaps, 0U);
  EXPECT_EQ(s.ring_overruns, 0U);
  EXPECT_EQ(s.samples_received, got.size());
}

TEST(PacedReader, UnplugDuringABusyStreamIsSeenAndStopStaysPrompt) {
  CountingPty unplugged;
  ASSERT_TRUE(unplugged.start());
  // The device vanishes mid-stream, while the reader paces it.
  CounterWriter writer(std::exchange(unplugged.pty.master, -1), 100, 20'000);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (!unplugged.dev->gone() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE(unplugged.dev->gone());
  EXPECT_FALSE(unplugged.dev->gone_reason().empty());

  CountingPty busy;
  ASSERT_TRUE(busy.start());
  CounterWriter writer2(busy.pty.master, 100);
  while (writer2.sent() < 20'000) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  const auto t0 = std::chrono::steady_clock::now();
  busy.dev.reset();  // stop_reader() while the stream is busy and the reader pauses
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::milliseconds(500));
}

TEST(PacedReader, WireFramesTornAcrossDrainsStillDecode) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  testing::FakeWirePeer::Options opt;
  opt.garbage_first = true;
  opt.samples_per_batch = 32;
  opt.batch_interval_us = 0;
  opt.split_pause_us = static_cast<int>(DrainPacer::kMaxPauseUs) + 5000;  // longer than any pause
  testing::FakeWirePeer peer(sv[1], opt);
  auto dev = open_wire_device(make_fd_transport(sv[0], "torn"));
  ASSERT_TRUE(dev) << dev.error().message;
  const std::uint64_t rejected_at_open = (*dev)->stats().frames_rejected;  // the leading garbage
  SampleRing ring(4096);
  ASSERT_TRUE((*dev)->start_stream(ring));
  std::vector<Sample> got;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (got.size() < 320 && std::chrono::steady_clock::now() < deadline) {
    if (pop_all(ring, got) == 0) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  ASSERT_TRUE((*dev)->stop_stream());
  ASSERT_GE(got.size(), 320U);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_EQ(got[i].seq, got[i - 1].seq + 1);
  const StreamStats s = (*dev)->stats();
  EXPECT_EQ(s.sequence_gaps, 0U);
  EXPECT_EQ(s.frames_rejected, rejected_at_open);  // no torn half was taken for a bad frame
}

}  // namespace
}  // namespace calib::drivers
