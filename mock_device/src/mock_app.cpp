// SPDX-License-Identifier: MIT
// The mock_device process and its poll loop (see mock_app.hpp).
#include "mock_app.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <chrono>
#include <climits>
#include <cstdio>
#include <iostream>
#include <memory>
#include <vector>

#include "families/family_app.hpp"
#include "replay_device.hpp"
#include "rig_server.hpp"
#include "sim_device.hpp"
#include "stats_writer.hpp"

namespace calib::mock {
namespace {

constexpr const char* kFirmwareVersion = "mock-1.0.0";
constexpr const char* kModel = "MOCK-IMU1";
constexpr std::int64_t kStatsPeriodNs = 1'000'000'000;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

std::string indexed(const std::string& base, int i, int n) {
  return n > 1 ? base + std::to_string(i) : base;
}

std::uint64_t device_seed(std::uint64_t seed, int i) {
  return seed + 0x9E3779B97F4A7C15ULL * static_cast<std::uint64_t>(i);
}

proto::DeviceInfo make_info(const Options& o, const std::string& serial) {
  proto::DeviceInfo info;
  info.vendor = "calibd";
  info.model = kModel;
  info.serial = serial;
  info.firmware = kFirmwareVersion;
  info.range_g = static_cast<std::uint16_t>(o.range_g);
  info.counts_per_g = static_cast<float>(o.counts_per_g);
  info.rates_hz = {25, 50, 100, 200, 400, 800, 1000, 1600, 2000, 3200, 4000, 8000};
  info.rate_hz = o.rate_hz;
  info.capabilities = proto::kCapCalibratedOutput | proto::kCapFlashCalibration;
  if (o.gyro) info.capabilities |= proto::kCapGyro;
  if (o.temperature) info.capabilities |= proto::kCapTemperature;
  info.flash_slots = 2;
  if (!o.vendor.empty()) info.vendor = o.vendor;
  if (!o.model.empty()) info.model = o.model;
  if (!o.firmware.empty()) info.firmware = o.firmware;
  return info;
}

int make_signal_fd() {
  sigset_t set;
  sigemptyset(&set);
  sigaddset(&set, SIGINT);
  sigaddset(&set, SIGTERM);
  sigprocmask(SIG_BLOCK, &set, nullptr);
  ::signal(SIGPIPE, SIG_IGN);
  ::signal(SIGHUP, SIG_IGN);
  return ::signalfd(-1, &set, SFD_CLOEXEC | SFD_NONBLOCK);
}

struct App {
  explicit App(const Options& options) : o(options) {}
  const Options& o;
  std::int64_t epoch_ns = now_ns();
  std::unique_ptr<Rig> rig;
  std::unique_ptr<RigServer> rig_server;
  std::vector<std::unique_ptr<SimDevice>> devices;
  std::unique_ptr<ReplayDevice> replay;
  std::unique_ptr<TrafficRecorder> recorder;
  std::int64_t next_stats_ns = 0;

  double rig_time(std::int64_t t_ns) const { return static_cast<double>(t_ns - epoch_ns) * 1e-9; }

  void write_truth() {
    if (o.truth_out.empty() || devices.empty()) return;
    nlohmann::json j;
    if (o.fixture > 1) {
      j = nlohmann::json::array();
      for (const auto& d : devices) j.push_back(truth_to_json(d->truth(), true));
    } else {
      j = truth_to_json(devices[0]->truth(), false);
    }
    write_json_atomically(o.truth_out, j);
  }

  void write_stats() {
    if (o.stats_out.empty()) return;
    nlohmann::json j;
    nlohmann::json arr = nlohmann::json::array();
    std::uint64_t frames = 0, samples = 0, last_update = 0;
    std::uint64_t corrupted = 0, garbage = 0, dropped = 0, refused = 0;
    for (const auto& d : devices) {
      nlohmann::json s = d->stats_json();
      frames += s["frames_sent"].get<std::uint64_t>();
      samples += s["samples_sent"].get<std::uint64_t>();
      last_update = std::max(last_update, s["flash_ops_last_update"].get<std::uint64_t>());
      corrupted += s["faults"]["corrupted_bytes"].get<std::uint64_t>();
      garbage += s["faults"]["garbage_bursts"].get<std::uint64_t>();
      dropped += s["faults"]["dropped_frames"].get<std::uint64_t>();
      refused += s["faults"]["refused_writes"].get<std::uint64_t>();
      arr.push_back(std::move(s));
    }
    j["frames_sent"] = frames;
    j["samples_sent"] = samples;
    j["flash_ops_last_update"] = last_update;
    j["faults_injected"] = {{"corrupted_bytes", corrupted},
                            {"garbage_bursts", garbage},
                            {"dropped_frames", dropped},
                            {"refused_writes", refused}};
    j["devices"] = std::move(arr);
    if (replay) j["replay_bytes_sent"] = replay->bytes_sent();
    write_json_atomically(o.stats_out, j);
  }

  Result<void> build() {
    rig = std::make_unique<Rig>(o.seed, o.g_mps2);
    rig->set_tilt_error_deg(o.tilt_error_deg);
    rig->set_tremor_mps2(o.tremor_mps2);
    if (!o.rig.empty()) {
      auto s = RigServer::listen(o.rig);
      if (!s) return std::unexpected(s.error());
      rig_server = std::move(*s);
    }
    if (!o.replay.empty()) return build_replay();
    std::vector<TruthParams> truths;
    if (!o.truth_in.empty()) {
      auto t = read_truth_file(o.truth_in);
      if (!t) return std::unexpected(t.error());
      if (static_cast<int>(t->size()) != o.fixture) {
        return fail(ErrorCode::kInvalidArgument,
                    "--truth has " + std::to_string(t->size()) + " devices, --fixture " + std::to_string(o.fixture));
      }
      truths = std::move(*t);
    }
    auto torn = parse_torn_mode(o.torn);
    if (!torn) return std::unexpected(torn.error());
    for (int i = 0; i < o.fixture; ++i) {
      const bool faulty = o.fault_device < 0 || o.fault_device == i;
      SimDeviceConfig c;
      c.index = i;
      TruthOptions to;
      to.counts_per_g = o.counts_per_g;
      to.housing_rotation_deg = o.housing_rotation_deg;
      to.quadratic = o.quadratic;
      to.temperature = o.temperature;
      to.g_mps2 = o.g_mps2;
      to.mounting_rotation_deg = o.fixture > 1 ? o.mounting_rotation_deg : 0.0;
      const std::string serial = "MOCK-" + std::to_string(o.seed) + "-" + std::to_string(i);
      if (truths.empty()) {
        c.truth = generate_truth(device_seed(o.seed, i), to, serial);
      } else {
        c.truth = truths[static_cast<std::size_t>(i)];
        if (c.truth.serial.empty()) c.truth.serial = serial;
        c.noise_from_truth = c.truth.noise_counts.squaredNorm() > 0.0;
      }
      c.sensor.range_g = o.range_g;
      c.sensor.counts_per_g = o.counts_per_g;
      c.noise_seed = device_seed(o.seed, i) ^ 0x6E6F697365ULL;
      c.noise_density_ug_rthz = o.noise_ug_rthz;
      c.firmware.info = make_info(o, c.truth.serial);
      c.firmware.declared_rate_hz = o.declared_rate_hz;
      if (o.stuck_accel) c.stuck_accel_counts = o.stuck_accel_counts;
      c.firmware.nak_writes = faulty && o.nak_writes;
      using FailStep = FirmwareConfig::FailStep;
      const FailStep step = o.fail_cal_step == "readback"  ? FailStep::kReadback
                            : o.fail_cal_step == "commit"  ? FailStep::kCommit
                            : o.fail_cal_step == "confirm" ? FailStep::kConfirm
                            : o.fail_cal_step == "output"  ? FailStep::kOutput
                            : o.fail_cal_step == "apply"   ? FailStep::kApply
                                                           : FailStep::kNone;
      c.firmware.fail_step = faulty ? step : FailStep::kNone;
      c.firmware.silent_cal_read = faulty && o.silent_cal_read;
      if (faulty) c.faults = {o.corrupt_rate, o.garbage_rate, o.drop_rate};
      c.fault_seed = device_seed(o.seed, i) ^ 0x6661756C74ULL;
      c.gyro = o.gyro;
      c.temperature = o.temperature;
      c.temp_start_c = o.temp_start_c;
      c.temp_drift_c_per_min = o.temp_drift_c_per_min;

      std::unique_ptr<NorFlash> flash;
      if (o.flash.empty()) {
        flash = std::make_unique<NorFlash>(kFlashBytes, o.program_unit);
      } else {
        auto f = NorFlash::open_file(indexed(o.flash, i, o.fixture), kFlashBytes, o.program_unit);
        if (!f) return std::unexpected(f.error());
        flash = std::move(*f);
      }
      if (faulty && o.power_cut_at_op > 0) {
        flash->arm_power_cut(o.power_cut_at_op, *torn, [] { ::_exit(kExitPowerCut); });
      }
      auto pty = PtyEndpoint::create(o.pty.empty() ? std::filesystem::path{}
                                                   : std::filesystem::path(indexed(o.pty, i, o.fixture)));
      if (!pty) return std::unexpected(pty.error());
      devices.push_back(
          std::make_unique<SimDevice>(std::move(c), std::move(flash), std::move(*pty), *rig, now_ns() - epoch_ns));
    }
    if (!o.record.empty()) {
      const auto& t = devices[0]->truth();
      auto r =
          TrafficRecorder::open(o.record, std::string(kModel) + " serial=" + t.serial, kFirmwareVersion, o.scenario);
      if (!r) return std::unexpected(r.error());
      recorder = std::move(*r);
      devices[0]->set_recorder(recorder.get(), now_ns() - epoch_ns);
    }
    write_truth();
    for (const auto& d : devices) {
      std::printf("device %d pty %s serial %s\n", static_cast<int>(&d - &devices[0]), d->pty().slave_path().c_str(),
                  d->truth().serial.c_str());
    }
    return {};
  }

  Result<void> build_replay() {
    auto log = read_traffic_log(o.replay);
    if (!log) return std::unexpected(log.error());
    auto pty = PtyEndpoint::create(o.pty.empty() ? std::filesystem::path{} : std::filesystem::path(o.pty));
    if (!pty) return std::unexpected(pty.error());
    std::printf("replay device=\"%s\" firmware=\"%s\" scenario=\"%s\" pty %s\n", log->device.c_str(),
                log->firmware.c_str(), log->scenario.c_str(), (*pty)->slave_path().c_str());
    replay = std::make_unique<ReplayDevice>(std::move(*log), std::move(*pty), now_ns() - epoch_ns);
    return {};
  }

  int loop(int sig_fd) {
    std::vector<pollfd> fds;
    for (;;) {
      const std::int64_t t = now_ns() - epoch_ns;
      fds.clear();
      fds.push_back({sig_fd, POLLIN, 0});
      std::int64_t deadline = t + kStatsPeriodNs;
      for (const auto& d : devices) {
        fds.push_back({d->fd(), static_cast<short>(POLLIN | (d->has_pending_output() ? POLLOUT : 0)), 0});
        deadline = std::min(deadline, d->next_deadline_ns());
      }
      if (replay) {
        fds.push_back({replay->fd(), static_cast<short>(POLLIN | (replay->has_pending_output() ? POLLOUT : 0)), 0});
        deadline = std::min(deadline, std::max(replay->next_deadline_ns(), t));
      }
      const std::size_t rig_first = fds.size();
      if (rig_server) {
        for (int fd : rig_server->fds()) fds.push_back({fd, POLLIN, 0});
      }
      const std::int64_t wait_ns = std::max<std::int64_t>(0, deadline - t);
      const timespec ts{static_cast<time_t>(wait_ns / 1'000'000'000), static_cast<long>(wait_ns % 1'000'000'000)};
      if (::ppoll(fds.data(), fds.size(), &ts, nullptr) < 0 && errno != EINTR) return 1;
      if (fds[0].revents & POLLIN) return 0;
      const std::int64_t now = now_ns() - epoch_ns;
      bool committed = false;
      bool truth_changed = false;
      for (std::size_t i = 0; i < devices.size(); ++i) {
        if (fds[1 + i].revents & POLLIN) devices[i]->on_readable(now);
        devices[i]->pump(now);
        committed |= devices[i]->take_committed();
        truth_changed |= devices[i]->take_truth_changed();
      }
      if (replay) {
        if (fds[1].revents & POLLIN) replay->on_readable(now);
        replay->pump(now);
      }
      if (rig_server) {
        for (std::size_t i = rig_first; i < fds.size(); ++i) {
          if (fds[i].revents & (POLLIN | POLLHUP | POLLERR))
            rig_server->on_readable(fds[i].fd, *rig, rig_time(now_ns()));
        }
      }
      if (truth_changed) write_truth();
      if (committed || now >= next_stats_ns) {
        write_stats();
        next_stats_ns = now + kStatsPeriodNs;
      }
    }
  }
};

}  // namespace

int run_mock(const Options& options) {
  if (options.family != "calibd-wire") return families::run_family_mock(options);
  const int sig_fd = make_signal_fd();
  App app(options);
  if (auto r = app.build(); !r) {
    std::cerr << "mock_device: " << r.error().message << "\n";
    return 2;
  }
  app.write_stats();
  std::printf("ready\n");
  std::fflush(stdout);
  const int status = app.loop(sig_fd);
  app.write_stats();
  ::close(sig_fd);
  return status;
}

}  // namespace calib::mock
