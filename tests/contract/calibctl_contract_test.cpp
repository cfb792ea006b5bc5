// SPDX-License-Identifier: MIT
// Contract: calibctl's daemon commands speak io.calibd correctly and print the JSON shapes
// that bars and rigs depend on. The real calibctl binary runs against an in-process
// server whose io.calibd handlers are scripted test doubles, and a fake rig socket that
// records the moves calibctl commands.
#include <sys/wait.h>

#include <fstream>
#include <mutex>

#include "test_paths.hpp"
#include "test_server.hpp"

namespace calib::contract {
namespace {

const std::string kCalibctl = calib::test::binary_dir() + "/tools/calibctl";

struct RunResult {
  int exit_code = -1;
  std::string out;
};

RunResult run(const std::string& args) {
  RunResult r;
  const std::string cmd = kCalibctl + " " + args + " </dev/null 2>/dev/null";
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) r.out.append(buf, n);
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Newline-delimited JSON rig: every move is recorded; status is "not settled" once after
// each move, then settled.
class FakeRig {
 public:
  explicit FakeRig(const std::string& path) : path_(path) {
    listen_fd_ = ::socket(AF_UNIX, SOCK_STREAM, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
    if (::bind(listen_fd_, reinterpret_cast<sockaddr*>(&addr), sizeof addr) != 0 || ::listen(listen_fd_, 2) != 0) {
      throw std::runtime_error("rig bind failed");
    }
    thread_ = std::thread([this] { serve(); });
  }
  ~FakeRig() {
    ::shutdown(listen_fd_, SHUT_RDWR);
    thread_.join();
    ::close(listen_fd_);
  }
  std::vector<json> moves() {
    std::lock_guard lock(mutex_);
    return moves_;
  }
  int status_polls() {
    std::lock_guard lock(mutex_);
    return polls_;
  }

 private:
  void serve() {
    const int fd = ::accept(listen_fd_, nullptr, nullptr);
    if (fd < 0) return;
    std::string in;
    char buf[1024];
    bool settled = true;
    for (;;) {
      const ssize_t n = ::recv(fd, buf, sizeof buf, 0);
      if (n <= 0) break;
      in.append(buf, static_cast<std::size_t>(n));
      for (std::size_t nl; (nl = in.find('\n')) != std::string::npos;) {
        const json req = json::parse(in.substr(0, nl));
        in.erase(0, nl + 1);
        json reply{{"ok", true}};
        std::lock_guard lock(mutex_);
        if (req.at("cmd") == "move") {
          moves_.push_back(req);
          settled = false;
          reply["settled"] = false;
        } else {
          ++polls_;
          reply["settled"] = settled;
          settled = true;
        }
        const std::string line = reply.dump() + "\n";
        ::send(fd, line.data(), line.size(), MSG_NOSIGNAL);
      }
    }
    ::close(fd);
  }

  std::string path_;
  int listen_fd_ = -1;
  std::thread thread_;
  std::mutex mutex_;
  std::vector<json> moves_;
  int polls_ = 0;
};

json device_json() {
  return {{"id", "calibd-wire:M1"},
          {"serial", "M1"},
          {"family", "calibd-wire"},
          {"vendor", "calibd"},
          {"model", "mock"},
          {"firmware", "1"},
          {"transport", "serial:/dev/pts/9"},
          {"state", "streaming"},
          {"stats",
           {{"samples_received", 100},
            {"sequence_gaps", 1},
            {"ring_overruns", 0},
            {"frames_rejected", 2},
            {"bytes_discarded", 3}}},
          {"session", nullptr}};
}

json solve_result() {
  return {{"model", "m9"},
          {"method", "autocal"},
          {"matrix", {{0.0024, 0, 0}, {0, 0.0024, 0}, {0, 0, 0.0024}}},
          {"bias", {1, 2, 3}},
          {"matrix_std", {{1e-6, 0, 0}, {0, 1e-6, 0}, {0, 0, 1e-6}}},
          {"bias_std", {0.1, 0.1, 0.1}},
          {"accepted", true},
          {"reasons", json::array()}};
}

// The scripted io.calibd: two poses; each prompt is answered (pose_done) once the rig has
// been commanded to that pose, so calibctl must drive the rig for the session to finish.
class FakeCalibd : public ::testing::Test {
 protected:
  void SetUp() override {
    rig_ = std::make_unique<FakeRig>((server_.dir() / "rig.sock").string());
    auto& s = server_.server();
    using control::VarlinkCall;
    using control::VarlinkReply;
    s.add_method("io.calibd.ListDevices", [](const VarlinkCall&, std::shared_ptr<VarlinkReply> r) {
      r->reply({{"devices", json::array({device_json()})}});
    });
    s.add_method("io.calibd.DescribeDevice", [](const VarlinkCall& c, std::shared_ptr<VarlinkReply> r) {
      if (c.parameters.value("id", "") != "calibd-wire:M1") {
        r->error("io.calibd.DeviceNotFound", {{"id", c.parameters.value("id", "")}});
        return;
      }
      r->reply({{"device", device_json()},
                {"calibration",
                 {{"generation", 4}, {"model", "m9"}, {"matrix", solve_result()["matrix"]}, {"bias", {1, 2, 3}}}}});
    });
    s.add_method(
        "io.calibd.WriteCalibration",
        [this](const VarlinkCall& c, std::shared_ptr<VarlinkReply> r) {
          std::lock_guard lock(mutex_);
          write_params_ = c.parameters;
          r->reply({{"generation", 5}, {"previous_generation", 4}, {"verified", true}});
        },
        control::Role::kAdmin);
    s.add_method("io.calibd.Export", [](const VarlinkCall& c, std::shared_ptr<VarlinkReply> r) {
      r->reply({{"format", c.parameters.value("format", "")}, {"content", "pose,x\n0,1\n"}});
    });
    s.add_method("io.calibd.StartSession", [this](const VarlinkCall& c, std::shared_ptr<VarlinkReply> r) {
      std::lock_guard lock(mutex_);
      start_params_ = c.parameters;
      r->reply(
          {{"session", "s1"},
           {"pose_count", 2},
           {"poses", {{{"gravity", {0, 0, 1}}, {"label", "+Z up"}}, {{"gravity", {1, 0, 0}}, {"label", "+X up"}}}}});
    });
    s.add_method("io.calibd.Subscribe", [this](const VarlinkCall&, std::shared_ptr<VarlinkReply> r) {
      subscriber_ = r;
      emit("state", "starting", {});
      prompt(0);
      // Polls the rig's record: a pose completes once calibctl has moved the rig there.
      auto t = server_.loop().add_timer(
          std::chrono::milliseconds(10), [this] { tick(); }, true);
      if (t) timer_ = *t;
    });
    s.add_method("io.calibd.GetResult", [](const VarlinkCall&, std::shared_ptr<VarlinkReply> r) {
      r->reply({{"session", "s1"},
                {"state", "done"},
                {"wall_s", 1.5},
                {"devices",
                 {{{"id", "calibd-wire:M1"},
                   {"serial", "M1"},
                   {"result", solve_result()},
                   {"written", true},
                   {"verified", true},
                   {"generation", 5},
                   {"error", nullptr}}}}});
    });
    ASSERT_TRUE(server_.start());
  }

  void emit(const std::string& type, const std::string& state, json extra) {
    extra["session"] = "s1";
    extra["seq"] = ++seq_;
    extra["state"] = state;
    extra["type"] = type;
    extra["time_s"] = 0.0;
    const bool last = type == "finished";
    subscriber_->reply({{"event", extra}}, !last);
  }
  void prompt(int index) {
    const json target = index == 0 ? json{0, 0, 1} : json{1, 0, 0};
    emit("prompt", "waiting_still",
         {{"prompt",
           {{"pose_index", index},
            {"pose_count", 2},
            {"target_gravity", target},
            {"label", index == 0 ? "+Z up" : "+X up"},
            {"picture", index == 0 ? "+z" : "+x"},
            {"pending", index == 0 ? json{0, 1} : json{1}},
            {"stillness", 0.0},
            {"progress", 0.0}}}});
  }
  void tick() {
    const auto moves = rig_->moves();
    if (static_cast<int>(moves.size()) <= done_) return;
    emit("pose_done", "waiting_still", {{"pose_index", done_}});
    ++done_;
    if (done_ == 1) {
      emit("retry", "waiting_still",
           {{"retry",
             {{"reason", "moved_during_collection"},
              {"detail", "the fixture moved during collection; hold it still"}}}});
      prompt(1);
      return;
    }
    server_.loop().cancel_timer(timer_);
    json outcome{{"id", "calibd-wire:M1"}, {"serial", "M1"},  {"result", solve_result()}, {"written", true},
                 {"verified", true},       {"generation", 5}, {"error", nullptr}};
    emit("device_done", "done", {{"device", "calibd-wire:M1"}, {"outcome", outcome}});
    emit("finished", "done", {});
  }

  TestServer server_;
  std::unique_ptr<FakeRig> rig_;
  std::shared_ptr<control::VarlinkReply> subscriber_;
  runtime::TimerId timer_ = 0;
  int seq_ = 0;
  int done_ = 0;
  std::mutex mutex_;
  json start_params_;
  json write_params_;
};

TEST_F(FakeCalibd, DevicesJsonHasTheDocumentedShape) {
  auto r = run("devices --json --socket " + server_.socket_path());
  ASSERT_EQ(r.exit_code, 0);
  const json out = json::parse(r.out);
  ASSERT_TRUE(out.is_array());
  ASSERT_EQ(out.size(), 1u);
  for (const char* k : {"id", "serial", "family", "state", "stats"}) EXPECT_TRUE(out[0].contains(k)) << k;
  for (const char* k : {"samples_received", "sequence_gaps", "ring_overruns", "frames_rejected"}) {
    EXPECT_TRUE(out[0]["stats"][k].is_number_integer()) << k;
  }
}

TEST_F(FakeCalibd, DeviceInfoJsonHasIdSerialCalibration) {
  auto r = run("device-info calibd-wire:M1 --json --socket " + server_.socket_path());
  ASSERT_EQ(r.exit_code, 0);
  const json out = json::parse(r.out);
  EXPECT_EQ(out.at("id"), "calibd-wire:M1");
  EXPECT_EQ(out.at("serial"), "M1");
  for (const char* k : {"generation", "model", "matrix", "bias"}) EXPECT_TRUE(out.at("calibration").contains(k)) << k;
  auto missing = run("device-info nope --json --socket " + server_.socket_path());
  EXPECT_EQ(missing.exit_code, 1);
}

TEST_F(FakeCalibd, CalibrateWithRigDrivesEveryPromptAndPrintsTheFinalObject) {
  auto r =
      run("calibrate calibd-wire:M1 --plan 6 --model m9 --method autocal --g 9.81 --collect-s 1.5 --write --yes --json "
          "--rig unix:" +
          (server_.dir() / "rig.sock").string() + " --socket " + server_.socket_path());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  const json out = json::parse(r.out);
  EXPECT_EQ(out.at("session"), "s1");
  EXPECT_TRUE(out.at("wall_s").is_number());
  ASSERT_EQ(out.at("devices").size(), 1u);
  const json& d = out["devices"][0];
  for (const char* k : {"id", "serial", "result", "written", "verified", "generation", "error"})
    EXPECT_TRUE(d.contains(k)) << k;
  EXPECT_EQ(d["result"]["model"], "m9");
  EXPECT_EQ(d["generation"], 5);
  EXPECT_TRUE(d["error"].is_null());
  const auto moves = rig_->moves();
  ASSERT_EQ(moves.size(), 2u);
  EXPECT_EQ(moves[0]["gravity"], json({0, 0, 1}));
  EXPECT_EQ(moves[1]["gravity"], json({1, 0, 0}));
  EXPECT_GT(moves[1]["duration_s"].get<double>(), 0.0);
  EXPECT_GE(rig_->status_polls(), 4) << "calibctl must poll until settled";
  std::lock_guard lock(mutex_);
  EXPECT_EQ(start_params_.at("devices"), json({"calibd-wire:M1"}));
  EXPECT_EQ(start_params_.at("plan"), "6");
  EXPECT_EQ(start_params_.at("model"), "m9");
  EXPECT_EQ(start_params_.at("method"), "autocal");
  EXPECT_EQ(start_params_.at("g_mps2"), 9.81);
  EXPECT_EQ(start_params_.at("collect_s"), 1.5);
  EXPECT_EQ(start_params_.at("write"), true);
}

TEST_F(FakeCalibd, CalibrateWriteWithoutYesRefusesWithoutATty) {
  auto r = run("calibrate calibd-wire:M1 --write --json --socket " + server_.socket_path());
  EXPECT_EQ(r.exit_code, 2);
  std::lock_guard lock(mutex_);
  EXPECT_TRUE(start_params_.is_null()) << "a session was started without consent";
}

TEST_F(FakeCalibd, WriteSendsTheSolveJsonAndNeedsConsent) {
  const std::string file = (server_.dir() / "cal.json").string();
  std::ofstream(file) << solve_result().dump();
  EXPECT_EQ(run("write calibd-wire:M1 --from " + file + " --socket " + server_.socket_path()).exit_code, 2);
  auto r = run("write calibd-wire:M1 --from " + file + " --yes --json --socket " + server_.socket_path());
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(json::parse(r.out).at("generation"), 5);
  std::lock_guard lock(mutex_);
  EXPECT_EQ(write_params_.at("device"), "calibd-wire:M1");
  EXPECT_EQ(write_params_.at("calibration").at("matrix"), solve_result()["matrix"]);
}

TEST_F(FakeCalibd, ExportPrintsTheContent) {
  auto r = run("export s1 --format csv --socket " + server_.socket_path());
  ASSERT_EQ(r.exit_code, 0);
  EXPECT_EQ(r.out, "pose,x\n0,1\n");
  EXPECT_NE(run("export s1 --format xml --socket " + server_.socket_path()).exit_code, 0);
}

TEST_F(FakeCalibd, HumanCalibrateShowsPicturesRetryAndTable) {
  auto r = run("calibrate calibd-wire:M1 --rig unix:" + (server_.dir() / "rig.sock").string() + " --socket " +
               server_.socket_path());
  ASSERT_EQ(r.exit_code, 0) << r.out;
  EXPECT_NE(r.out.find("▲  UP"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("+Z face up"), std::string::npos);
  EXPECT_NE(r.out.find("+X face up"), std::string::npos);
  EXPECT_NE(r.out.find("retry: the fixture moved"), std::string::npos);
  EXPECT_NE(r.out.find("ACCEPTED"), std::string::npos);
  EXPECT_NE(r.out.find("±"), std::string::npos);
}

TEST(Calibctl, UnreachableDaemonFailsCleanly) {
  EXPECT_EQ(run("devices --json --socket /nonexistent-calibd/x.sock").exit_code, 1);
}

}  // namespace
}  // namespace calib::contract
