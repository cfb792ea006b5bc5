// SPDX-License-Identifier: MIT
// Prompts an operator can act on (issue 12 §2), through the real mock_device, calibd and
// calibctl: requests that cannot succeed are refused when the session starts, with typed
// errors that calibctl prints as sentences (finding 3).
#include <gtest/gtest.h>
#include <pty.h>

#include "session_control_harness.hpp"

using namespace calib::simtest;

namespace {

// calibctl with its stdin on a pseudo-terminal (so it may ask [y/N]); stdout and stderr
// to `out_file`. The master side stays open (nobody answers) until destruction.
class TtyCalibctl {
 public:
  TtyCalibctl(std::vector<std::string> args, const std::string& out_file) : out_file_(out_file) {
    args.insert(args.begin(), Binaries{}.calibctl);
    int slave = -1;
    if (::openpty(&master_, &slave, nullptr, nullptr, nullptr) != 0) return;
    pid_ = ::fork();
    if (pid_ == 0) {
      const int fd = ::open(out_file.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
      ::dup2(slave, 0);
      ::dup2(fd, 1);
      ::dup2(fd, 2);
      std::vector<char*> argv;
      for (auto& a : args) argv.push_back(a.data());
      argv.push_back(nullptr);
      ::execv(argv[0], argv.data());
      _exit(127);
    }
    ::close(slave);
  }
  ~TtyCalibctl() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      ::waitpid(pid_, nullptr, 0);
    }
    if (master_ >= 0) ::close(master_);
  }
  TtyCalibctl(const TtyCalibctl&) = delete;
  TtyCalibctl& operator=(const TtyCalibctl&) = delete;
  // Exit status, or -1 when it is still running after `timeout_s` (e.g. waiting for an answer).
  int wait(double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    int status = 0;
    while (Clock::now() < deadline) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  std::string output() const { return read_file(out_file_); }

 private:
  std::string out_file_;
  int master_ = -1;
  pid_t pid_ = -1;
};

// The whole line of `text` holding `needle` (empty when absent).
std::string line_with(const std::string& text, const std::string& needle) {
  const auto at = text.find(needle);
  if (at == std::string::npos) return "";
  const auto begin = text.rfind('\n', at);
  const auto from = begin == std::string::npos ? 0 : begin + 1;
  return text.substr(from, text.find('\n', at) - from);
}

std::size_t session_count(const TempDir& dir) {
  Varlink v(dir / "calibd.sock");
  return v.call("io.calibd.ListSessions", json::object())["parameters"]["sessions"].size();
}

}  // namespace

TEST(EarlyChecks, APlanTooSmallForTheModelIsRefusedAtOnce) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const std::string sock = dir / "calibd.sock";

  // On the socket: a typed error naming the fewest poses, for StartSession and CheckSession.
  Varlink v(sock);
  for (const char* method : {"io.calibd.StartSession", "io.calibd.CheckSession"}) {
    const json r = v.call(method, {{"devices", serials}, {"plan", "6"}});
    ASSERT_EQ(r.value("error", ""), "io.calibd.InsufficientPlan") << method << " " << r.dump();
    EXPECT_EQ(r["parameters"]["minimum_poses"], 9) << r.dump();
    EXPECT_EQ(r["parameters"]["poses"], 6) << r.dump();
    EXPECT_EQ(r["parameters"]["model"], "m9") << r.dump();
    EXPECT_EQ(r["parameters"]["method"], "autocal") << r.dump();
  }
  const json ok = v.call("io.calibd.CheckSession", {{"devices", serials}, {"plan", "12"}});
  ASSERT_TRUE(ok.contains("parameters")) << ok.dump();
  EXPECT_EQ(ok["parameters"]["pose_count"], 12);
  EXPECT_EQ(ok["parameters"]["minimum_poses"], 9);

  // calibctl: refused at once, as a sentence, nothing collected.
  const auto t0 = Clock::now();
  auto [rc, out] = run_calibctl(dir, {"calibrate", "--socket", sock, serials[0], "--plan", "6"}, 20, "plan6.out");
  const double took_s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("plan 6 has 6 poses, but model m9 with method autocal needs at least 9"), std::string::npos)
      << out;
  EXPECT_EQ(out.find("io.calibd."), std::string::npos) << "raw error: " << out;
  EXPECT_LT(took_s, 5.0);
  EXPECT_EQ(session_count(dir), 0U);
  std::printf("[ figures  ] --plan 6 m9/autocal refused after %.2f s\n", took_s);
}

TEST(EarlyChecks, WriteToADeviceWithoutFlashIsRefusedBeforeTheQuestion) {
  if (::geteuid() != 0) GTEST_SKIP() << "write: true needs admin rights (root)";
  TempDir dir;
  // An x-IMU3: no flash calibration.
  Process mock({Binaries{}.mock, "--family", "x-imu3", "--pty", dir / "imu", "--seed", "7"}, dir / "mock.log");
  ASSERT_TRUE(wait_for([&] { return mock.output().find("ready") != std::string::npos; }, 10.0)) << mock.output();
  auto calibd = start_calibd(dir, {dir / "imu" + "?family=x-imu3"});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  const std::string sock = dir / "calibd.sock";

  // On a terminal (where calibctl asks [y/N]): no question, the reason as a sentence.
  TtyCalibctl ctl({"calibrate", "--socket", sock, serials[0], "--write"}, dir / "write.out");
  const int rc = ctl.wait(10);
  const std::string out = ctl.output();
  EXPECT_EQ(rc, 1) << "still waiting for an answer? " << out;
  EXPECT_EQ(out.find("[y/N]"), std::string::npos) << out;
  EXPECT_NE(out.find("cannot do this: the device has no flash calibration"), std::string::npos) << out;
  EXPECT_EQ(out.find("io.calibd."), std::string::npos) << "raw error: " << out;

  // With --yes (scripts): the same sentence, from StartSession's own check.
  auto [yrc, yout] = run_calibctl(dir, {"calibrate", "--socket", sock, serials[0], "--write", "--yes"}, 20, "yes.out");
  EXPECT_EQ(yrc, 1) << yout;
  EXPECT_NE(yout.find("has no flash calibration"), std::string::npos) << yout;
  EXPECT_EQ(yout.find("io.calibd."), std::string::npos) << "raw error: " << yout;
  EXPECT_EQ(session_count(dir), 0U);
}

namespace {

// mock_device with its rig and `noise_ug_rthz` of white noise (at 100 Hz, σ = D·√50 µg).
std::unique_ptr<Process> start_noisy_mock(const TempDir& dir, const std::string& noise_ug_rthz) {
  auto p = std::make_unique<Process>(
      std::vector<std::string>{Binaries{}.mock, "--pty", dir / "imu", "--rig", dir / "rig.sock", "--seed", "7",
                               "--noise-ug-rthz", noise_ug_rthz},
      dir / "mock.log");
  wait_for([&] { return p->output().find("ready") != std::string::npos; }, 10.0);
  return p;
}

}  // namespace

TEST(NoisySensor, TheStillThresholdAdaptsToTheMeasuredNoiseAndSaysSo) {
  TempDir dir;
  auto mock = start_noisy_mock(dir, "1130");  // σ ≈ 8 mg = 0.078 m/s², above the 0.05 m/s² ceiling
  auto calibd = start_calibd_with(dir, {});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  UidProcess ctl(0,
                 {Binaries{}.calibctl, "calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "6",
                  "--model", "m12", "--method", "six-position", "--collect-s", "0.5"},
                 dir / "calibrate.out");
  const auto t0 = Clock::now();
  ASSERT_TRUE(wait_for([&] { return ctl.output().find("collected") != std::string::npos; }, 20)) << ctl.output();
  const double took_s = std::chrono::duration<double>(Clock::now() - t0).count();
  ctl.signal(SIGINT);
  ctl.wait(15);
  const std::string out = ctl.output();
  const auto said = out.find("still threshold raised");
  ASSERT_NE(said, std::string::npos) << out;
  EXPECT_LT(said, out.find("collected")) << out;
  EXPECT_NE(out.find("measured noise σ 0.0"), std::string::npos) << out;
  std::printf("[ figures  ] 8 mg sensor: first pose collected %.1f s after calibrate started;%s\n", took_s,
              line_with(out, "still threshold raised").c_str());
}

TEST(NoisySensor, ADeviceTooNoisyToBeStillIsReportedWithNumbers) {
  TempDir dir;
  auto mock = start_noisy_mock(dir, "3000");  // σ ≈ 21 mg = 0.21 m/s²: 3σ above the 0.4 m/s² limit
  auto calibd = start_calibd_with(dir, {});
  auto serials = wait_devices(dir, 1);
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  UidProcess ctl(0,
                 {Binaries{}.calibctl, "calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "6",
                  "--model", "m12", "--method", "six-position"},
                 dir / "calibrate.out");
  ASSERT_TRUE(wait_for([&] { return ctl.output().find("too noisy") != std::string::npos; }, 20)) << ctl.output();
  // The event on the socket carries the numbers.
  const std::string id = wait_newest_session(dir);
  Varlink v(dir / "calibd.sock");
  ASSERT_TRUE(v.send("io.calibd.Subscribe", {{"session", id}}, true));
  json retry;
  while (auto r = v.receive(5.0)) {
    const json ev = (*r)["parameters"]["event"];
    if (ev.value("type", "") == "retry" && ev["retry"]["reason"] == "too_noisy") {
      retry = ev["retry"];
      break;
    }
  }
  ctl.signal(SIGINT);
  ctl.wait(15);
  ASSERT_TRUE(retry.is_object()) << ctl.output();
  EXPECT_NEAR(retry["noise_mps2"].get<double>(), 0.208, 0.04) << retry.dump();
  EXPECT_NEAR(retry["threshold_mps2"].get<double>(), 0.4, 1e-9) << retry.dump();
  EXPECT_TRUE(retry["axis"] == "x" || retry["axis"] == "y" || retry["axis"] == "z") << retry.dump();
  const std::string out = ctl.output();
  const std::string line = line_with(out, "too noisy");
  EXPECT_NE(line.find("retry:"), std::string::npos) << line;
  EXPECT_NE(line.find("m/s²"), std::string::npos) << line;
  EXPECT_NE(line.find("mount the sensor firmly"), std::string::npos) << line;
  std::printf("[ figures  ] 21 mg sensor: %s\n", line.c_str());
}

TEST(PromptPicture, AFixtureRestingInAnotherPendingPoseIsShownAsThatPose) {
  TempDir dir;
  auto [mock, calibd, serials] = start_one_device_station_with(dir, {});
  ASSERT_EQ(serials.size(), 1U) << calibd->output();
  {
    Rig rig(dir / "rig.sock");
    ASSERT_TRUE(rig.ok());
    ASSERT_TRUE(rig.move({0.0, 1.0, 0.0}, 0.3).value("ok", false));  // +Y up: pose 3 of the six faces
    std::this_thread::sleep_for(std::chrono::milliseconds(600));
  }
  UidProcess ctl(0,
                 {Binaries{}.calibctl, "calibrate", "--socket", dir / "calibd.sock", serials[0], "--plan", "6",
                  "--model", "m12", "--method", "six-position", "--collect-s", "0.5"},
                 dir / "calibrate.out");
  ASSERT_TRUE(wait_for([&] { return ctl.output().find("✓ pose") != std::string::npos; }, 20)) << ctl.output();
  // On the socket: the prompt of pose 2 (+Y up) before its collection ends, and progress of pose 2.
  const std::string id = wait_newest_session(dir);
  Varlink v(dir / "calibd.sock");
  ASSERT_TRUE(v.send("io.calibd.Subscribe", {{"session", id}}, true));
  std::vector<json> events;
  while (auto r = v.receive(3.0)) {
    const json ev = (*r)["parameters"]["event"];
    events.push_back(ev);
    if (ev.value("type", "") == "pose_done") break;
  }
  ctl.signal(SIGINT);
  ctl.wait(15);
  ASSERT_FALSE(events.empty());
  ASSERT_EQ(events.back().value("type", ""), "pose_done") << ctl.output();
  EXPECT_EQ(events.back()["pose_index"], 2);
  int shown = -1;
  for (const auto& ev : events) {
    if (ev["type"] == "prompt" || ev["type"] == "progress") shown = ev["prompt"]["pose_index"];
  }
  EXPECT_EQ(shown, 2) << "the screen showed pose " << shown << " while pose 2 was collected";
  const std::string out = ctl.output();
  const auto said = out.find("already in a pending pose: collecting +Y up");
  ASSERT_NE(said, std::string::npos) << out;
  EXPECT_LT(said, out.find("✓ pose 3 collected")) << out;
}
