// SPDX-License-Identifier: MIT
// Hostile and absurd devices through the real binaries (issue 13, findings 9 and 10): a
// mock_device whose INFO carries terminal escapes, or declares an impossible rate or
// sensitivity, or sends readings far beyond its range or faster than declared, attached to
// the real calibd; calibctl's human output, the daemon's log and the socket replies are
// checked for what reaches the operator.
#include <sys/wait.h>

#include "calib/client/varlink_client.hpp"
#include "idl_checker.hpp"
#include "process.hpp"
#include "test_paths.hpp"
#include "test_server.hpp"

namespace calib::contract {
namespace {

const std::string kBin = calib::test::binary_dir();

bool has_raw_controls(const std::string& s) {
  for (unsigned char c : s) {
    if ((c < 0x20 && c != '\n') || c == 0x7F) return true;
  }
  return false;
}

std::string calibctl(const std::string& args) {
  const std::string cmd = kBin + "/tools/calibctl " + args + " </dev/null 2>&1";
  std::string out;
  FILE* p = ::popen(cmd.c_str(), "r");
  if (p == nullptr) return out;
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  ::pclose(p);
  return out;
}

class MockAndCalibd : public ::testing::Test {
 protected:
  void TearDown() override {
    client_.reset();
    daemon_.reset();
    mock_.reset();
    if (!dir_.empty()) std::filesystem::remove_all(dir_);
  }

  // Starts a mock with `mock_args` and calibd on it; false when either did not come up.
  void start(std::vector<std::string> mock_args) {
    dir_ = make_temp_dir();
    const std::string d = dir_.string();
    std::vector<std::string> argv{kBin + "/mock_device/mock_device", "--pty", d + "/imu0", "--seed", "7"};
    argv.insert(argv.end(), mock_args.begin(), mock_args.end());
    mock_ = std::make_unique<Process>(argv, d + "/mock.log");
    ASSERT_TRUE(wait_for([&] { return std::filesystem::exists(d + "/imu0"); }, std::chrono::seconds(10)))
        << file_text(d + "/mock.log");
    socket_ = d + "/run/calibd.sock";
    daemon_ = start_calibd_on_device(kBin, d, socket_, d + "/imu0", "info");
    ASSERT_TRUE(std::filesystem::exists(socket_)) << file_text(d + "/calibd.log");
    auto c = calibctl::VarlinkClient::connect(socket_);
    ASSERT_TRUE(c) << c.error().message;
    client_ = std::make_unique<calibctl::VarlinkClient>(std::move(*c));
  }

  json devices() {
    auto r = client_->call("io.calibd.ListDevices", json::object(), 5000);
    if (!r || !r->error.empty()) return json::array();
    EXPECT_EQ(validate_reply(idl_, "ListDevices", r->parameters), "") << r->parameters.dump();
    return r->parameters.value("devices", json::array());
  }
  bool wait_device(json& out, const std::function<bool(const json&)>& pred, std::chrono::milliseconds limit) {
    return wait_for(
        [&] {
          for (const auto& d : devices()) {
            if (pred(d)) {
              out = d;
              return true;
            }
          }
          return false;
        },
        limit);
  }
  std::string log() const { return file_text((dir_ / "calibd.log").string()); }

  IdlInterface idl_ = IdlParser(file_text(calib::test::source_dir() + "/proto/control/io.calibd.varlink")).parse();
  std::filesystem::path dir_;
  std::string socket_;
  std::unique_ptr<Process> mock_;
  std::unique_ptr<Process> daemon_;
  std::unique_ptr<calibctl::VarlinkClient> client_;
};

TEST_F(MockAndCalibd, TerminalEscapesInDeviceStringsReachNoTerminalAndSplitNoLogLine) {
  start({"--model", "\x1B[2J\x07MOD\nEL", "--vendor", "\x1B]0;pwned\x07", "--firmware",
         "1.0\r\x9B"
         "1m"});
  json dev;
  ASSERT_TRUE(wait_device(
      dev, [](const json&) { return true; }, std::chrono::seconds(15)))
      << log();
  EXPECT_EQ(dev.value("model", ""), "\\x1B[2J\\x07MOD\\x0AEL");
  EXPECT_FALSE(has_raw_controls(dev.value("vendor", "") + dev.value("firmware", "")));
  ASSERT_TRUE(dev.contains("warnings")) << dev.dump();
  EXPECT_NE(dev["warnings"].dump().find("identity strings sanitised"), std::string::npos) << dev.dump();

  const std::string list = calibctl("devices --socket " + socket_);
  EXPECT_NE(list.find(dev.value("id", "?")), std::string::npos) << list;
  EXPECT_FALSE(has_raw_controls(list)) << list;
  const std::string info = calibctl("device-info " + dev.value("id", "?") + " --socket " + socket_);
  EXPECT_FALSE(has_raw_controls(info)) << info;
  EXPECT_NE(info.find("model \\x1B[2J\\x07MOD\\x0AEL  firmware"), std::string::npos) << "one line: " << info;
  EXPECT_NE(info.find("warning: identity strings sanitised"), std::string::npos) << info;

  const std::string text = log();
  EXPECT_FALSE(has_raw_controls(text)) << text;
  bool attach_line = false;
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    if (line.find("attached") != std::string::npos) attach_line = line.find("MOD\\x0AEL") != std::string::npos;
    EXPECT_NE(line.rfind("EL ", 0), 0U) << "a log line was split: " << line;
  }
  EXPECT_TRUE(attach_line) << text;
}

TEST_F(MockAndCalibd, AnImpossibleDeclaredRateIsRefusedAtAttachWithTheReason) {
  start({"--declared-rate", "4294967295"});
  EXPECT_TRUE(wait_for([&] { return log().find("declares a rate of 4294967295 Hz") != std::string::npos; },
                       std::chrono::seconds(15)))
      << log();
  EXPECT_TRUE(devices().empty());
}

TEST_F(MockAndCalibd, AnImpossibleSensitivityIsRefusedAtAttachWithTheReason) {
  start({"--counts-per-g", "1e-30"});
  EXPECT_TRUE(wait_for([&] { return log().find("sensitivity of 1e-30 counts/g") != std::string::npos; },
                       std::chrono::seconds(15)))
      << log();
  EXPECT_TRUE(devices().empty());
}

TEST_F(MockAndCalibd, ReadingsBeyondTheFullRangeAreCountedAndNeverCollected) {
  start({"--stuck-accel-counts", "2147483647"});
  json dev;
  ASSERT_TRUE(wait_device(
      dev, [](const json& d) { return d["stats"].value("samples_out_of_range", 0) > 200; }, std::chrono::seconds(15)))
      << log();
  const json& st = dev["stats"];
  EXPECT_GE(st.value("frames_rejected", 0), st.value("samples_out_of_range", 0));
  EXPECT_GE(st.value("samples_out_of_range", 0) + 100, st.value("samples_received", 0)) << st.dump();
  EXPECT_NE(dev["warnings"].dump().find("beyond the declared full range"), std::string::npos) << dev.dump();
  // A session sees no sample at all, so no pose is ever accepted: stillness stays 0.
  auto s = client_->call("io.calibd.StartSession",
                         {{"devices", {dev["id"]}}, {"plan", "6"}, {"model", "m6"}, {"collect_s", 0.2}}, 5000);
  ASSERT_TRUE(s && s->error.empty()) << (s ? s->parameters.dump() : s.error().message);
  const std::string session = s->parameters.value("session", "");
  std::this_thread::sleep_for(std::chrono::seconds(2));
  auto list = client_->call("io.calibd.ListSessions", json::object(), 5000);
  ASSERT_TRUE(list && list->error.empty()) << (list ? list->parameters.dump() : list.error().message);
  bool found = false;
  for (const auto& row : list->parameters.value("sessions", json::array())) {
    if (row.value("session", "") != session) continue;
    found = true;
    EXPECT_EQ(row.value("poses_done", -1), 0) << row.dump();
  }
  EXPECT_TRUE(found) << list->parameters.dump();
}

TEST_F(MockAndCalibd, StreamingAtTenTimesTheDeclaredRateIsAWarning) {
  start({"--rate", "1000", "--declared-rate", "100"});
  json dev;
  ASSERT_TRUE(wait_device(
      dev, [](const json& d) { return d["stats"].value("rate_excess_windows", 0) >= 1; }, std::chrono::seconds(15)))
      << log() << devices().dump();
  EXPECT_NE(dev["warnings"].dump().find("streams faster than declared"), std::string::npos) << dev.dump();
}

}  // namespace
}  // namespace calib::contract
