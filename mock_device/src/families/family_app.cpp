// SPDX-License-Identifier: MIT
// The --family process: builds the simulator, rig and rig socket, runs the loop (see family_app.hpp).
#include "families/family_app.hpp"

#include <poll.h>
#include <signal.h>
#include <sys/signalfd.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <iostream>

#include "families/mavlink_sim.hpp"
#include "families/witmotion_sim.hpp"
#include "families/ximu3_sim.hpp"
#include "rig_server.hpp"
#include "stats_writer.hpp"

namespace calib::mock::families {
namespace {

constexpr std::int64_t kStatsPeriodNs = 1'000'000'000;

std::int64_t now_ns() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now().time_since_epoch())
      .count();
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

Result<std::unique_ptr<FamilySim>> make_sim(const Options& o, std::unique_ptr<PtyEndpoint> pty, const Rig& rig,
                                            std::int64_t t) {
  FamilyConfig c;
  c.seed = o.seed;
  c.counts_per_g = o.counts_per_g;
  c.range_g = o.range_g;
  c.noise_ug_rthz = o.noise_ug_rthz;
  c.g_mps2 = o.g_mps2;
  c.imus = o.imus;
  c.settings_file = o.flash;
  c.pty_link = o.pty;
  c.lost_reply_rate = o.lost_reply_rate;
  c.nak_writes = o.nak_writes;
  c.reset_at_write = o.reset_at_write;
  c.lost_param_echo = o.lost_param_echo;
  if (o.family == "x-imu3") return std::make_unique<XImu3Sim>(c, o.ximu3_lost_echoes_at_write, std::move(pty), rig, t);
  if (o.family == "mavlink-ardupilot") {
    return std::make_unique<MavlinkSim>(Autopilot::kArduPilot, c, std::move(pty), rig, t);
  }
  if (o.family == "mavlink-px4") return std::make_unique<MavlinkSim>(Autopilot::kPx4, c, std::move(pty), rig, t);
  if (o.family == "witmotion") {
    c.counts_per_g = 32768.0 / 16.0;  // the 0x51 scale: v/32768·16 g
    c.range_g = 16.0;
    WitMotionModel m;
    m.offset_lsb_counts = {
        o.witmotion_offset_lsb_counts, o.witmotion_offset_lsb_counts,
        o.witmotion_z_offset_lsb_counts > 0.0 ? o.witmotion_z_offset_lsb_counts : o.witmotion_offset_lsb_counts};
    if (o.witmotion_offsets.size() == 3) {
      m.initial_offsets = {static_cast<std::int16_t>(o.witmotion_offsets[0]),
                           static_cast<std::int16_t>(o.witmotion_offsets[1]),
                           static_cast<std::int16_t>(o.witmotion_offsets[2])};
    }
    m.lose_offset_write = o.witmotion_lose_offset_write;
    return std::make_unique<WitMotionSim>(c, m, std::move(pty), rig, t);
  }
  return fail(ErrorCode::kInvalidArgument, "unknown family " + o.family);
}

}  // namespace

int run_family_mock(const Options& o) {
  const int sig_fd = make_signal_fd();
  const std::int64_t epoch = now_ns();
  // The rig's clock is the simulator's: both count from the process start.
  Rig rig(o.seed, o.g_mps2);
  rig.set_tilt_error_deg(o.tilt_error_deg);
  rig.set_tremor_mps2(o.tremor_mps2);
  std::unique_ptr<RigServer> rig_server;
  if (!o.rig.empty()) {
    auto s = RigServer::listen(o.rig);
    if (!s) {
      std::cerr << "mock_device: " << s.error().message << "\n";
      return 2;
    }
    rig_server = std::move(*s);
  }
  auto pty = PtyEndpoint::create(o.pty.empty() ? std::filesystem::path{} : std::filesystem::path(o.pty));
  if (!pty) {
    std::cerr << "mock_device: " << pty.error().message << "\n";
    return 2;
  }
  auto sim = make_sim(o, std::move(*pty), rig, now_ns() - epoch);
  if (!sim) {
    std::cerr << "mock_device: " << sim.error().message << "\n";
    return 2;
  }
  FamilySim& d = **sim;
  if (!o.truth_out.empty()) write_json_atomically(o.truth_out, d.truth_json());
  auto write_stats = [&] {
    if (!o.stats_out.empty()) write_json_atomically(o.stats_out, {{"family", o.family}, {"devices", {d.stats_json()}}});
  };
  write_stats();
  std::printf("device 0 pty %s serial %s family %s\n", d.slave_path().c_str(), d.serial().c_str(), o.family.c_str());
  std::printf("ready\n");
  std::fflush(stdout);
  std::vector<pollfd> fds;
  std::int64_t next_stats = 0;
  int status = 0;
  for (;;) {
    const std::int64_t t = now_ns() - epoch;
    fds.clear();
    fds.push_back({sig_fd, POLLIN, 0});
    fds.push_back({d.fd(), static_cast<short>(POLLIN | (d.has_pending_output() ? POLLOUT : 0)), 0});  // -1: ignored
    if (rig_server) {
      for (int fd : rig_server->fds()) fds.push_back({fd, POLLIN, 0});
    }
    const std::int64_t wait =
        std::clamp<std::int64_t>(std::min(d.next_deadline_ns(), t + kStatsPeriodNs) - t, 0, kStatsPeriodNs);
    const timespec ts{static_cast<time_t>(wait / 1'000'000'000), static_cast<long>(wait % 1'000'000'000)};
    if (::ppoll(fds.data(), fds.size(), &ts, nullptr) < 0 && errno != EINTR) {
      status = 1;
      break;
    }
    if (fds[0].revents & POLLIN) break;
    const std::int64_t now = now_ns() - epoch;
    if (fds[1].revents & POLLIN) d.on_readable(now);
    d.pump(now);
    if (rig_server) {
      for (std::size_t i = 2; i < fds.size(); ++i) {
        if (fds[i].revents & (POLLIN | POLLHUP | POLLERR)) {
          rig_server->on_readable(fds[i].fd, rig, static_cast<double>(now_ns() - epoch) * 1e-9);
        }
      }
    }
    if (now >= next_stats) {
      write_stats();
      next_stats = now + kStatsPeriodNs;
    }
  }
  write_stats();
  ::close(sig_fd);
  return status;
}

}  // namespace calib::mock::families
