// SPDX-License-Identifier: MIT
// End-to-end ingest benchmark: N simulated IMUs at R Hz for T seconds through the real path
// (mock_device over ptys → serial transport → calibd-wire device reader threads → SPSC rings
// → one consumer thread), printing samples received, expected (from the mock's own
// --stats-out count, cross-checked against R×T), lost, sequence gaps, ring overruns, frames
// rejected and the CPU time of this (receiving) process from getrusage, with the consumer
// thread's own share (the rest is the reader threads: docs/drivers.md §6.1).
//
// Usage: bench_ingest --devices N --rate R --seconds T [--mock PATH] [--ring SAMPLES]
#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <thread>
#include <vector>

#include "calib/drivers/wire_device.hpp"

namespace fs = std::filesystem;
using calib::drivers::SampleRing;

namespace {

struct Args {
  int devices = 1;
  std::uint32_t rate_hz = 1000;
  double seconds = 5.0;
  std::string mock;
  std::size_t ring = 16384;
};

bool parse_args(int argc, char** argv, Args& a) {
#ifdef CALIB_MOCK_DEVICE
  a.mock = CALIB_MOCK_DEVICE;
#endif
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    if (i + 1 >= argc) return false;
    const char* v = argv[++i];
    if (k == "--devices")
      a.devices = std::atoi(v);
    else if (k == "--rate")
      a.rate_hz = static_cast<std::uint32_t>(std::atol(v));
    else if (k == "--seconds")
      a.seconds = std::atof(v);
    else if (k == "--mock")
      a.mock = v;
    else if (k == "--ring")
      a.ring = static_cast<std::size_t>(std::atol(v));
    else
      return false;
  }
  return a.devices >= 1 && a.devices <= 16 && a.rate_hz > 0 && a.seconds > 0 && !a.mock.empty();
}

double cpu_seconds() {
  rusage ru{};
  ::getrusage(RUSAGE_SELF, &ru);
  return static_cast<double>(ru.ru_utime.tv_sec + ru.ru_stime.tv_sec) +
         static_cast<double>(ru.ru_utime.tv_usec + ru.ru_stime.tv_usec) / 1e6;
}

double thread_cpu_seconds() {
  timespec ts{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + static_cast<double>(ts.tv_nsec) / 1e9;
}

struct ConsumerCounts {
  std::uint64_t samples = 0;
  std::uint64_t seq_breaks = 0;  // seen by the consumer, independent of the driver's counter
  std::uint32_t last_seq = 0;
  bool started = false;
};

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (!parse_args(argc, argv, args)) {
    std::fprintf(stderr, "usage: bench_ingest --devices N(1..16) --rate R --seconds T [--mock PATH] [--ring N]\n");
    return 2;
  }
  std::string tmpl = (fs::temp_directory_path() / "calib-ingest-XXXXXX").string();
  const fs::path dir = ::mkdtemp(tmpl.data());
  const fs::path stats_path = dir / "stats.json";
  const std::string pty_base = (dir / "imu").string();

  const std::vector<std::string> mock_argv = {args.mock,
                                              "--fixture",
                                              std::to_string(args.devices),
                                              "--rate",
                                              std::to_string(args.rate_hz),
                                              "--pty",
                                              pty_base,
                                              "--seed",
                                              "1",
                                              "--stats-out",
                                              stats_path.string()};
  std::vector<char*> cargv;
  for (const auto& s : mock_argv) cargv.push_back(const_cast<char*>(s.c_str()));
  cargv.push_back(nullptr);
  pid_t mock_pid = -1;
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_addopen(&fa, 1, "/dev/null", O_WRONLY, 0);
  if (posix_spawn(&mock_pid, args.mock.c_str(), &fa, nullptr, cargv.data(), environ) != 0) {
    std::fprintf(stderr, "cannot start %s\n", args.mock.c_str());
    std::error_code ec;
    fs::remove_all(dir, ec);
    return 1;
  }
  posix_spawn_file_actions_destroy(&fa);
  auto cleanup = [&] {
    if (mock_pid > 0) {
      ::kill(mock_pid, SIGTERM);
      int st = 0;
      ::waitpid(mock_pid, &st, 0);
      mock_pid = -1;
    }
  };
  struct RemoveDir {  // the temp dir goes on every exit path
    fs::path path;
    ~RemoveDir() {
      std::error_code ec;
      fs::remove_all(path, ec);
    }
  } remove_dir{dir};

  // The mock names its links PATH0..PATH{N-1} in fixture mode, PATH for a single device.
  auto pty_path = [&](int d) { return args.devices == 1 ? pty_base : pty_base + std::to_string(d); };
  for (int i = 0; i < 500; ++i) {  // wait up to 10 s for every pty link
    bool all = true;
    for (int d = 0; d < args.devices; ++d) all = all && fs::exists(pty_path(d));
    if (all) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }

  std::vector<std::unique_ptr<calib::drivers::Device>> devices;
  std::vector<std::unique_ptr<SampleRing>> rings;
  for (int d = 0; d < args.devices; ++d) {
    const std::string path = pty_path(d);
    auto dev = calib::drivers::open_wire_device(calib::drivers::make_serial_transport(path, {.baud = 921600}));
    if (!dev) {
      std::fprintf(stderr, "open %s: %s\n", path.c_str(), dev.error().message.c_str());
      cleanup();
      return 1;
    }
    if (auto r = (*dev)->set_rate(args.rate_hz); !r) {
      std::fprintf(stderr, "set_rate on %s: %s\n", path.c_str(), r.error().message.c_str());
    }
    devices.push_back(std::move(*dev));
    rings.push_back(std::make_unique<SampleRing>(args.ring));
  }

  std::atomic<bool> stop{false};
  std::vector<ConsumerCounts> counts(devices.size());
  double consumer_cpu = 0.0;  // written by the consumer, read after join()
  std::thread consumer([&] {
    std::array<calib::drivers::Sample, 512> buf{};
    while (true) {
      const bool stopping = stop.load();
      std::size_t total = 0;
      for (std::size_t d = 0; d < rings.size(); ++d) {
        std::size_t n = 0;
        while ((n = rings[d]->pop_bulk(buf)) > 0) {
          total += n;
          ConsumerCounts& c = counts[d];
          for (std::size_t i = 0; i < n; ++i) {
            if (c.started && buf[i].seq != c.last_seq + 1) ++c.seq_breaks;
            c.started = true;
            c.last_seq = buf[i].seq;
          }
          c.samples += n;
        }
      }
      if (stopping && total == 0) {
        consumer_cpu = thread_cpu_seconds();
        return;
      }
      if (total == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
  });

  const double cpu0 = cpu_seconds();
  const auto t0 = std::chrono::steady_clock::now();
  for (std::size_t d = 0; d < devices.size(); ++d) {
    if (auto r = devices[d]->start_stream(*rings[d]); !r) {
      std::fprintf(stderr, "start_stream %zu: %s\n", d, r.error().message.c_str());
    }
  }
  std::this_thread::sleep_for(std::chrono::duration<double>(args.seconds));
  for (auto& dev : devices) {
    if (auto r = dev->stop_stream(); !r) std::fprintf(stderr, "stop_stream: %s\n", r.error().message.c_str());
  }
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  stop.store(true);
  consumer.join();
  const double cpu = cpu_seconds() - cpu0;

  std::vector<calib::drivers::StreamStats> st;
  std::vector<std::string> serials;
  for (auto& dev : devices) {
    st.push_back(dev->stats());
    serials.push_back(dev->identity().serial);
  }
  devices.clear();
  cleanup();  // SIGTERM: the mock writes its final statistics

  std::uint64_t expected = 0;
  std::string expected_source = "rate x time";
  std::vector<std::uint64_t> sent(st.size(), 0);
  try {
    nlohmann::json j = nlohmann::json::parse(std::ifstream(stats_path));
    for (const auto& dj : j.at("devices")) {
      const auto idx = dj.at("index").get<std::size_t>();
      if (idx < sent.size()) sent[idx] = dj.at("samples_sent").get<std::uint64_t>();
    }
    expected = j.at("samples_sent").get<std::uint64_t>();
    expected_source = "mock --stats-out samples_sent";
  } catch (const std::exception& e) {
    std::fprintf(stderr, "no mock statistics (%s); using rate x time\n", e.what());
    expected = static_cast<std::uint64_t>(args.rate_hz * wall * static_cast<double>(args.devices));
  }

  std::uint64_t received = 0, gaps = 0, overruns = 0, rejected = 0, discarded = 0, consumed = 0, breaks = 0;
  for (std::size_t d = 0; d < st.size(); ++d) {
    received += st[d].samples_received;
    gaps += st[d].sequence_gaps;
    overruns += st[d].ring_overruns;
    rejected += st[d].frames_rejected;
    discarded += st[d].bytes_discarded;
    consumed += counts[d].samples;
    breaks += counts[d].seq_breaks;
  }
  const std::uint64_t lost = expected > consumed ? expected - consumed : 0;
  const double nominal = static_cast<double>(args.rate_hz) * wall * args.devices;

  std::printf("bench_ingest devices=%d rate_hz=%u seconds=%.1f (wall %.2f s) ring=%zu\n", args.devices, args.rate_hz,
              args.seconds, wall, rings.empty() ? 0 : rings[0]->capacity());
  std::printf("  samples received (driver)   %llu\n", static_cast<unsigned long long>(received));
  std::printf("  samples consumed (rings)    %llu\n", static_cast<unsigned long long>(consumed));
  std::printf("  samples expected            %llu  [%s; nominal rate x wall = %.0f]\n",
              static_cast<unsigned long long>(expected), expected_source.c_str(), nominal);
  std::printf("  lost                        %llu\n", static_cast<unsigned long long>(lost));
  std::printf("  sequence gaps               %llu  (consumer-side seq breaks %llu)\n",
              static_cast<unsigned long long>(gaps), static_cast<unsigned long long>(breaks));
  std::printf("  ring overruns               %llu\n", static_cast<unsigned long long>(overruns));
  std::printf("  frames rejected             %llu  (bytes discarded %llu)\n", static_cast<unsigned long long>(rejected),
              static_cast<unsigned long long>(discarded));
  std::printf("  cpu (receiving process)     %.2f s = %.1f %% of one core\n", cpu, 100.0 * cpu / wall);
  std::printf("    of which consumer thread  %.2f s = %.1f %% (the rest: reader threads)\n", consumer_cpu,
              100.0 * consumer_cpu / wall);
  for (std::size_t d = 0; d < st.size(); ++d) {
    if (sent[d] != counts[d].samples || st[d].sequence_gaps != 0 || st[d].ring_overruns != 0) {
      std::printf("  device %zu (%s): sent %llu consumed %llu gaps %llu overruns %llu\n", d, serials[d].c_str(),
                  static_cast<unsigned long long>(sent[d]), static_cast<unsigned long long>(counts[d].samples),
                  static_cast<unsigned long long>(st[d].sequence_gaps),
                  static_cast<unsigned long long>(st[d].ring_overruns));
    }
  }
  const bool ok = lost == 0 && gaps == 0 && overruns == 0 && consumed == expected;
  std::printf("  verdict                     %s\n", ok ? "PASS (0 lost, 0 gaps, 0 overruns)" : "FAIL");
  return ok ? 0 : 1;
}
