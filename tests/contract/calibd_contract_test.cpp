// SPDX-License-Identifier: MIT
// Contract: the real calibd binary, with one mock_device over a pty, answers every
// io.calibd method it is asked with replies, errors and events that conform to
// proto/control/io.calibd.varlink (types, required fields, enum values, declared errors),
// and a 6-pose session driven through the rig socket streams well-formed, gap-free events.
#include <sys/wait.h>

#include "daemon_rig.hpp"
#include "idl_checker.hpp"
#include "process.hpp"
#include "test_paths.hpp"
#include "test_server.hpp"

namespace calib::contract {
namespace {

const std::string kBin = calib::test::binary_dir();

IdlInterface interface_idl() {
  return IdlParser(file_text(calib::test::source_dir() + "/proto/control/io.calibd.varlink")).parse();
}

class RealCalibd : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = make_temp_dir();
    const std::string d = dir_.string();
    mock_ = std::make_unique<Process>(
        std::vector<std::string>{kBin + "/mock_device/mock_device", "--pty", d + "/imu0", "--rig", d + "/rig.sock",
                                 "--seed", "7", "--flash", d + "/flash.bin"},
        d + "/mock.log");
    ASSERT_TRUE(
        wait_for([&] { return std::filesystem::exists(d + "/imu0") && std::filesystem::exists(d + "/rig.sock"); },
                 std::chrono::seconds(10)))
        << file_text(d + "/mock.log");
    socket_ = d + "/run/calibd.sock";
    daemon_ = start_calibd_on_device(kBin, d, socket_, d + "/imu0", "warn");
    ASSERT_TRUE(std::filesystem::exists(socket_)) << file_text(d + "/calibd.log");
    auto c = calibctl::VarlinkClient::connect(socket_);
    ASSERT_TRUE(c) << c.error().message;
    client_ = std::make_unique<calibctl::VarlinkClient>(std::move(*c));
    ASSERT_TRUE(wait_for(
        [&] {
          auto r = client_->call("io.calibd.ListDevices", json::object(), 5000);
          if (r && r->error.empty() && !r->parameters["devices"].empty()) {
            device_id_ = r->parameters["devices"][0].value("id", "");
            return true;
          }
          return false;
        },
        std::chrono::seconds(15)))
        << file_text(d + "/calibd.log");
  }
  void TearDown() override {
    client_.reset();
    if (daemon_) {
      const int status = daemon_->stop();
      EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0)
          << "calibd did not exit cleanly on SIGTERM: " << status;
    }
    mock_.reset();
    std::filesystem::remove_all(dir_);
  }

  // Calls and checks the reply (or error) against the interface.
  calibctl::VarlinkMessage checked_call(const std::string& method, const json& params) {
    auto r = client_->call("io.calibd." + method, params, 30000);
    EXPECT_TRUE(r) << method << ": " << (r ? "" : r.error().message);
    if (!r) return {};
    if (r->error.empty()) {
      EXPECT_EQ(validate_reply(idl_, method, r->parameters), "") << r->parameters.dump();
    } else {
      EXPECT_EQ(validate_error(idl_, r->error, r->parameters), "") << r->parameters.dump();
    }
    return *r;
  }

  IdlInterface idl_ = interface_idl();
  std::filesystem::path dir_;
  std::string socket_;
  std::string device_id_;
  std::unique_ptr<Process> mock_;
  std::unique_ptr<Process> daemon_;
  std::unique_ptr<calibctl::VarlinkClient> client_;
};

TEST_F(RealCalibd, IntrospectionServesTheInterfaceFile) {
  auto r = client_->call("org.varlink.service.GetInterfaceDescription", {{"interface", "io.calibd"}}, 5000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->parameters.value("description", ""),
            file_text(calib::test::source_dir() + "/proto/control/io.calibd.varlink"));
  auto info = client_->call("org.varlink.service.GetInfo", json::object(), 5000);
  ASSERT_TRUE(info);
  EXPECT_TRUE(info->error.empty());
}

TEST_F(RealCalibd, DeviceMethodsConform) {
  checked_call("ListDevices", json::object());
  auto d = checked_call("DescribeDevice", {{"id", device_id_}});
  EXPECT_TRUE(d.error.empty()) << d.error;
  checked_call("ReadCalibration", {{"device", device_id_}});
  checked_call("ListSessions", json::object());
}

TEST_F(RealCalibd, ErrorsAreDeclaredAndTyped) {
  EXPECT_EQ(checked_call("DescribeDevice", {{"id", "no-such-device"}}).error, "io.calibd.DeviceNotFound");
  EXPECT_EQ(checked_call("GetResult", {{"session", "no-such-session"}}).error, "io.calibd.SessionNotFound");
  EXPECT_EQ(checked_call("StartSession", {{"devices", {device_id_}}, {"plan", "7"}}).error,
            "io.calibd.InvalidParameter");
  EXPECT_EQ(checked_call("StartSession", {{"devices", {"no-such-device"}}}).error, "io.calibd.DeviceNotFound");
  EXPECT_EQ(checked_call("Export", {{"session", "no-such-session"}, {"format", "csv"}}).error,
            "io.calibd.SessionNotFound");
  EXPECT_EQ(checked_call("DeviceHistory", {{"device", "no-such-device"}}).error, "io.calibd.DeviceNotFound");
  EXPECT_EQ(checked_call("DeviceHistory", {{"device", device_id_}, {"limit", 0}}).error, "io.calibd.InvalidParameter");
  auto r = client_->call("io.calibd.NoSuchMethod", json::object(), 5000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "org.varlink.service.MethodNotFound");
}

TEST_F(RealCalibd, SixPoseSessionStreamsConformingGapFreeEvents) {
  auto rig = calibctl::RigClient::connect((dir_ / "rig.sock").string());
  ASSERT_TRUE(rig) << rig.error().message;
  auto started = checked_call(
      "StartSession",
      {{"devices", {device_id_}}, {"plan", "6"}, {"model", "m12"}, {"method", "six-position"}, {"collect_s", 0.5}});
  ASSERT_TRUE(started.error.empty()) << started.error << " " << started.parameters.dump();
  const std::string session = started.parameters.at("session");
  auto events = calibctl::VarlinkClient::connect(socket_);
  ASSERT_TRUE(events);
  ASSERT_TRUE(events->send("io.calibd.Subscribe", {{"session", session}}, true));
  std::int64_t last_seq = 0;
  std::set<std::string> types;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  for (;;) {
    ASSERT_LT(std::chrono::steady_clock::now(), deadline) << "session did not finish";
    auto m = events->receive(30000);
    ASSERT_TRUE(m) << m.error().message;
    ASSERT_TRUE(m->error.empty()) << m->error << m->parameters.dump();
    ASSERT_EQ(validate_reply(idl_, "Subscribe", m->parameters), "") << m->parameters.dump();
    const json& ev = m->parameters["event"];
    EXPECT_EQ(ev["session"], session);
    EXPECT_EQ(ev["seq"].get<std::int64_t>(), last_seq + 1) << "event gap";
    last_seq = ev["seq"].get<std::int64_t>();
    types.insert(ev["type"].get<std::string>());
    if (ev["type"] == "prompt") {
      const json& t = ev["prompt"]["target_gravity"];
      const std::array<double, 3> up{t[0].get<double>(), t[1].get<double>(), t[2].get<double>()};
      auto moved = rig->move_and_settle(up, 0.3);
      ASSERT_TRUE(moved) << moved.error().message;
    }
    if (!m->continues) {
      EXPECT_EQ(ev["type"], "finished");
      break;
    }
  }
  EXPECT_TRUE(types.contains("prompt"));
  EXPECT_TRUE(types.contains("pose_done"));
  EXPECT_TRUE(types.contains("device_done"));
  auto result = checked_call("GetResult", {{"session", session}});
  ASSERT_TRUE(result.error.empty());
  EXPECT_EQ(result.parameters["state"], "done") << result.parameters.dump();
  ASSERT_EQ(result.parameters["devices"].size(), 1u);
  EXPECT_TRUE(result.parameters["devices"][0]["result"].is_object());
  for (const char* fmt : {"json", "yaml", "csv", "kalibr"}) {
    auto e = checked_call("Export", {{"session", session}, {"format", fmt}});
    EXPECT_TRUE(e.error.empty()) << fmt;
    EXPECT_FALSE(e.parameters.value("content", "").empty()) << fmt;
  }
  auto history = checked_call("DeviceHistory", {{"device", device_id_}});
  ASSERT_TRUE(history.error.empty()) << history.error;
  ASSERT_EQ(history.parameters["sessions"].size(), 1u) << history.parameters.dump();
  EXPECT_EQ(history.parameters["sessions"][0]["session"], session);
  EXPECT_TRUE(history.parameters["sessions"][0]["outcome"]["result"].is_object());
  // A late subscriber gets the stored events replayed, from the given seq on.
  auto late = calibctl::VarlinkClient::connect(socket_);
  ASSERT_TRUE(late);
  ASSERT_TRUE(late->send("io.calibd.Subscribe", {{"session", session}, {"from_seq", last_seq - 2}}, true));
  std::vector<std::int64_t> replayed;
  for (;;) {
    auto m = late->receive(5000);
    ASSERT_TRUE(m);
    ASSERT_TRUE(m->error.empty()) << m->error;
    replayed.push_back(m->parameters["event"]["seq"].get<std::int64_t>());
    if (!m->continues) break;
  }
  EXPECT_EQ(replayed, (std::vector<std::int64_t>{last_seq - 1, last_seq}));
}

}  // namespace
}  // namespace calib::contract
