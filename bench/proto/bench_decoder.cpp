// SPDX-License-Identifier: MIT
// bench_decoder: throughput of the streaming wire decoder (bytes/s and frames/s) on a
// realistic stream of sample-batch frames, beside a memcpy of the same buffer measured in
// the same run; prints the decoder/memcpy ratio at the end. Also CRC-32C per path.
//   bench_decoder [--benchmark_repetitions=5] (the summary then uses the medians)
#include <benchmark/benchmark.h>

#include <cstdio>
#include <cstring>
#include <map>
#include <random>
#include <set>
#include <string>
#include <vector>

#include "cal_crc32c_impl.h"
#include "calib/proto/wire.hpp"

namespace {

using calib::proto::EncodedFrame;
using calib::proto::FrameDecoder;
using calib::proto::FrameView;
using calib::proto::PayloadBuffer;
using calib::proto::SampleBatch;

struct Stream {
  std::vector<std::uint8_t> bytes;
  std::size_t frames = 0;
};

// ~4 MiB of SAMPLES frames as a device streaming at 8 kHz sends them: accel near 1 g with
// noise, `per_batch` samples per frame, consecutive sequence numbers and timestamps.
Stream make_stream(std::size_t per_batch, std::uint8_t flags) {
  std::mt19937_64 rng(7);
  std::normal_distribution<double> noise(0.0, 4.0);
  Stream s;
  std::uint32_t seq = 0;
  std::uint16_t frame_seq = 0;
  while (s.bytes.size() < (4U << 20)) {
    SampleBatch b;
    b.first_seq = seq;
    b.t0_us = seq * 125ULL;
    b.period_ns = 125000;
    b.flags = flags;
    b.count = static_cast<std::uint8_t>(per_batch);
    for (std::size_t i = 0; i < per_batch; ++i) {
      b.samples[i].accel = {static_cast<std::int32_t>(31 + noise(rng)), static_cast<std::int32_t>(-17 + noise(rng)),
                            static_cast<std::int32_t>(2048 + noise(rng))};
      b.samples[i].gyro = {static_cast<std::int32_t>(noise(rng)), static_cast<std::int32_t>(noise(rng)),
                           static_cast<std::int32_t>(noise(rng))};
      b.samples[i].temp_centi_c = 2500;
    }
    PayloadBuffer payload{};
    const std::size_t n = encode_samples(b, payload).value();
    EncodedFrame frame{};
    const std::size_t m =
        calib::proto::encode_frame(calib::proto::MsgType::kSamples, frame_seq++, std::span(payload).first(n), frame)
            .value();
    s.bytes.insert(s.bytes.end(), frame.begin(), frame.begin() + static_cast<std::ptrdiff_t>(m));
    ++s.frames;
    seq += static_cast<std::uint32_t>(per_batch);
  }
  return s;
}

const Stream& stream_for(std::int64_t kind) {
  static const Stream full = make_stream(40, 0);  // 40 accel samples, ~510-byte frames
  static const Stream small = make_stream(8, 0);  // 8 samples: 1 ms batches at 8 kHz
  static const Stream imu = make_stream(18, calib::proto::kSampleHasGyro | calib::proto::kSampleHasTemp);
  return kind == 0 ? full : kind == 1 ? small : imu;
}

const char* kind_name(std::int64_t kind) {
  return kind == 0 ? "accel40" : kind == 1 ? "accel8" : "imu18";
}

void BM_Decode(benchmark::State& state) {
  const Stream& s = stream_for(state.range(0));
  std::size_t frames = 0;
  for (auto _ : state) {
    FrameDecoder dec;
    dec.feed(s.bytes, [&](const FrameView& f) {
      benchmark::DoNotOptimize(f.payload.data());
      ++frames;
    });
  }
  if (frames != s.frames * state.iterations()) state.SkipWithError("decoder lost frames");
  state.SetBytesProcessed(static_cast<std::int64_t>(s.bytes.size() * state.iterations()));
  state.counters["frames/s"] = benchmark::Counter(static_cast<double>(frames), benchmark::Counter::kIsRate);
  state.SetLabel(kind_name(state.range(0)));
}

void BM_DecodeAndParse(benchmark::State& state) {
  const Stream& s = stream_for(state.range(0));
  std::size_t samples = 0;
  SampleBatch batch;
  for (auto _ : state) {
    FrameDecoder dec;
    dec.feed(s.bytes, [&](const FrameView& f) {
      if (calib::proto::parse_samples(f.payload, batch)) samples += batch.count;
    });
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(s.bytes.size() * state.iterations()));
  state.counters["samples/s"] = benchmark::Counter(static_cast<double>(samples), benchmark::Counter::kIsRate);
  state.SetLabel(kind_name(state.range(0)));
}

void BM_Memcpy(benchmark::State& state) {
  const Stream& s = stream_for(state.range(0));
  std::vector<std::uint8_t> dst(s.bytes.size());
  for (auto _ : state) {
    std::memcpy(dst.data(), s.bytes.data(), s.bytes.size());
    benchmark::ClobberMemory();
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(s.bytes.size() * state.iterations()));
  state.SetLabel(kind_name(state.range(0)));
}

void BM_Crc32c(benchmark::State& state) {
  std::vector<std::uint8_t> buf(4096);
  for (std::size_t i = 0; i < buf.size(); ++i) buf[i] = static_cast<std::uint8_t>(i * 31);
  const bool hw = state.range(0) == 1;
  if (hw && cal_crc32c_hw_available() == 0) {
    state.SkipWithError("no SSE4.2");
    return;
  }
  for (auto _ : state) {
    benchmark::DoNotOptimize(hw ? cal_crc32c_hw(0, buf.data(), buf.size())
                                : cal_crc32c_table(0, buf.data(), buf.size()));
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(buf.size() * state.iterations()));
  state.SetLabel(hw ? "sse4.2" : "table");
}

BENCHMARK(BM_Memcpy)->DenseRange(0, 2);
BENCHMARK(BM_Decode)->DenseRange(0, 2);
BENCHMARK(BM_DecodeAndParse)->DenseRange(0, 2);
BENCHMARK(BM_Crc32c)->DenseRange(0, 1);

// Console output plus a summary: decoder throughput relative to memcpy, per stream kind.
class RatioReporter : public benchmark::ConsoleReporter {
 public:
  void ReportRuns(const std::vector<Run>& runs) override {
    // With --benchmark_repetitions the median aggregate wins over the single runs.
    for (const auto& r : runs) {
      auto it = r.counters.find("bytes_per_second");
      if (it == r.counters.end() || r.error_occurred) continue;
      const std::string name = r.run_name.str();
      const bool median = r.run_type == Run::RT_Aggregate && r.aggregate_name == "median";
      if (median || (r.run_type == Run::RT_Iteration && medians_.count(name) == 0)) {
        bps_[name] = it->second;
        if (median) medians_.insert(name);
      }
    }
    ConsoleReporter::ReportRuns(runs);
  }
  void print_ratios() const {
    std::printf("\nthroughput summary (MB/s = 1e6 bytes/s)\n");
    for (int k = 0; k < 3; ++k) {
      const std::string suffix = "/" + std::to_string(k);
      const double mem = value("BM_Memcpy" + suffix);
      const double dec = value("BM_Decode" + suffix);
      const double parse = value("BM_DecodeAndParse" + suffix);
      std::printf(
          "%-8s memcpy %9.1f MB/s | decode %8.1f MB/s (%.3f of memcpy) | decode+parse %8.1f MB/s "
          "(%.3f)\n",
          kind_name(k), mem / 1e6, dec / 1e6, mem > 0 ? dec / mem : 0.0, parse / 1e6, mem > 0 ? parse / mem : 0.0);
    }
  }

 private:
  double value(const std::string& name) const {
    auto it = bps_.find(name);
    return it == bps_.end() ? 0.0 : it->second;
  }
  std::map<std::string, double> bps_;
  std::set<std::string> medians_;
};

}  // namespace

int main(int argc, char** argv) {
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  RatioReporter reporter;
  benchmark::RunSpecifiedBenchmarks(&reporter);
  reporter.print_ratios();
  benchmark::Shutdown();
  return 0;
}
