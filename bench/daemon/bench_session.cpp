// SPDX-License-Identifier: MIT
// Throughput of the event-loop side of a session: samples per second through the still
// detector alone, and through a whole Session (detector, classifier, collection, events) for
// a 12-pose plan with four devices. The daemon needs a few thousand samples/s per device; the
// figures show how much of one core that costs.
#include <benchmark/benchmark.h>

#include <random>

#include "calib/session/session.hpp"

namespace {

using namespace calib;

std::vector<drivers::Sample> still_samples(const Eigen::Vector3d& up, int n, std::uint32_t& seq, std::mt19937& rng) {
  std::normal_distribution<double> noise(0.0, 2.2);
  std::vector<drivers::Sample> out(static_cast<std::size_t>(n));
  for (auto& s : out) {
    s.seq = seq++;
    s.t_us = s.seq * 10000ULL;
    for (int k = 0; k < 3; ++k) {
      s.accel[static_cast<std::size_t>(k)] = static_cast<std::int32_t>(std::lround(2048.0 * up[k] + noise(rng)));
    }
  }
  return out;
}

void BM_StillDetector(benchmark::State& state) {
  signal::StillDetectorConfig cfg;
  cfg.ceiling_units = 10.0;
  signal::StillDetector det(cfg, 100.0);
  std::mt19937 rng(1);
  std::uint32_t seq = 0;
  const auto samples = still_samples(Eigen::Vector3d::UnitZ(), 4096, seq, rng);
  for (auto _ : state) {
    for (const auto& s : samples) benchmark::DoNotOptimize(det.push(s));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<std::int64_t>(samples.size()));
}
BENCHMARK(BM_StillDetector);

struct NullObserver final : session::SessionObserver {
  std::size_t events = 0;
  Result<void> on_event(const std::string&, const session::SessionEvent&) override {
    ++events;
    return {};
  }
  Result<void> on_pose_window(const std::string&, const std::string&, int, const solver::PoseWindow&,
                              std::span<const drivers::Sample>) override {
    return {};
  }
  Result<void> on_pose_status(const std::string&, int, session::PoseStatus) override { return {}; }
  Result<void> on_outcome(const std::string&, const session::DeviceOutcome&) override { return {}; }
  Result<void> on_flash_begin(const std::string&, const std::string&, std::uint32_t) override { return {}; }
  Result<void> on_flash_write(const std::string&, const std::string&, std::uint32_t, std::optional<std::uint32_t>,
                              std::optional<std::uint32_t>, const std::string&) override {
    return {};
  }
  Result<void> on_state(const std::string&, session::SessionState, double) override { return {}; }
  Result<void> on_restore_pending(const std::string&, const std::string&, std::uint32_t,
                                  const flash::LostRecord&) override {
    return {};
  }
};

struct DropExecutor final : runtime::Executor {
  void submit(runtime::WorkerJob) override {}
};

// Minimal device: only identity and capabilities are used by the collection phase.
struct StubDevice final : drivers::Device {
  drivers::Identity ident;
  drivers::Capabilities caps;
  const drivers::Identity& identity() const override { return ident; }
  const drivers::Capabilities& capabilities() const override { return caps; }
  Result<void> start_stream(drivers::SampleRing&) override { return {}; }
  Result<void> stop_stream() override { return {}; }
  drivers::StreamStats stats() const override { return {}; }
  bool gone() const override { return false; }
  Result<void> set_rate(std::uint32_t) override { return {}; }
  Result<void> set_output_mode(drivers::OutputMode) override { return {}; }
  Result<drivers::CalibrationState> read_calibration() override { return drivers::CalibrationState{}; }
  Result<drivers::CalibrationState> write_calibration(const drivers::Calibration&, std::uint32_t) override {
    return drivers::CalibrationState{};
  }
};

void BM_SessionFourDevices(benchmark::State& state) {
  constexpr int kDevices = 4;
  auto plan = *session::builtin_plan(12);
  std::mt19937 rng(2);
  std::vector<std::vector<std::vector<drivers::Sample>>> data(kDevices);
  for (int d = 0; d < kDevices; ++d) {
    std::uint32_t seq = 0;
    for (const auto& p : plan) {
      auto s = still_samples(Eigen::Vector3d::Zero(), 20, seq, rng);  // "moving": near zero, refused as too weak
      auto still = still_samples(p.up, 220, seq, rng);
      s.insert(s.end(), still.begin(), still.end());
      data[static_cast<std::size_t>(d)].push_back(std::move(s));
    }
  }
  std::int64_t samples = 0;
  for (auto _ : state) {
    NullObserver obs;
    DropExecutor exec;
    session::SessionOptions o;
    o.plan = plan;
    std::vector<session::SlotSpec> slots;
    std::vector<std::shared_ptr<StubDevice>> devs;
    for (int d = 0; d < kDevices; ++d) {
      auto dev = std::make_shared<StubDevice>();
      dev->ident.serial = "D" + std::to_string(d);
      dev->caps.counts_per_g = 2048;
      dev->caps.rate_hz = 100;
      slots.push_back({dev->ident.serial, dev->ident.serial});
      devs.push_back(dev);
    }
    session::SessionDeps deps;
    deps.executor = &exec;
    deps.observer = &obs;
    deps.now_s = [] { return 0.0; };
    deps.mono_s = [] { return 0.0; };
    auto s = std::make_shared<session::Session>("bench", o, slots, deps);
    for (auto& d : devs) s->attach(d->ident.serial, d);
    s->start();
    for (std::size_t p = 0; p < plan.size(); ++p) {
      for (int d = 0; d < kDevices; ++d) {
        const auto& chunk = data[static_cast<std::size_t>(d)][p];
        s->feed(devs[static_cast<std::size_t>(d)]->ident.serial, chunk);
        samples += static_cast<std::int64_t>(chunk.size());
      }
    }
    if (s->poses_done() != 12) state.SkipWithError("session did not complete the plan");
  }
  state.SetItemsProcessed(samples);
}
BENCHMARK(BM_SessionFourDevices)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
