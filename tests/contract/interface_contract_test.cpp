// SPDX-License-Identifier: MIT
// Contract: proto/control/io.calibd.varlink is well-formed varlink IDL, declares what
// calibd promises (methods, typed errors, event fields), and the server serves exactly
// that text through org.varlink.service.
#include <fstream>
#include <sstream>

#include "idl_checker.hpp"
#include "test_paths.hpp"
#include "test_server.hpp"

namespace calib::contract {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

const std::string kIdlPath = calib::test::source_dir() + "/proto/control/io.calibd.varlink";

IdlInterface parsed() {
  return IdlParser(read_file(kIdlPath)).parse();
}

std::set<std::string> field_names(const std::vector<IdlField>& fields) {
  std::set<std::string> out;
  for (const auto& f : fields) out.insert(f.name);
  return out;
}

TEST(InterfaceFile, ParsesAsVarlinkIdlAndEveryTypeIsDefined) {
  IdlInterface idl;
  ASSERT_NO_THROW(idl = parsed());
  EXPECT_EQ(idl.name, "io.calibd");
  for (const auto& name : idl.referenced) {
    EXPECT_TRUE(idl.structs.contains(name) || idl.enums.contains(name)) << "undefined type " << name;
  }
}

TEST(InterfaceFile, CheckerRejectsBrokenIdl) {
  // The checker itself must be able to fail.
  EXPECT_THROW(IdlParser("interface io.x\nmethod A(x: Missing -> ()").parse(), std::runtime_error);
  EXPECT_THROW(IdlParser("interface io.x\nmethod a() -> ()").parse(), std::runtime_error);
  EXPECT_THROW(IdlParser("interface io.x\ntype T (a, b: int)").parse(), std::runtime_error);
  EXPECT_THROW(IdlParser("interface io.x\nerror E (x: ??int)").parse(), std::runtime_error);
  auto ok = IdlParser("interface io.x\ntype T (a: ?[]float)\nmethod M(t: T) -> ()").parse();
  EXPECT_EQ(ok.structs.at("T").at(0).type, "?[]float");
  auto undefined = IdlParser("interface io.x\nmethod M(t: T) -> ()").parse();
  EXPECT_TRUE(undefined.referenced.contains("T") && !undefined.structs.contains("T"));
}

TEST(InterfaceFile, DeclaresEveryMethodOfTheControlPlane) {
  const auto idl = parsed();
  for (const char* m :
       {"ListDevices", "DescribeDevice", "StartSession", "Subscribe", "ConfirmPose", "SkipPose", "RedoPose", "Abort",
        "GetResult", "WriteCalibration", "ReadCalibration", "Export", "ListSessions"}) {
    EXPECT_TRUE(idl.methods.contains(m)) << m;
  }
  const auto& start = idl.methods.at("StartSession").first;
  const auto names = field_names(start);
  for (const char* f :
       {"devices", "plan", "poses", "model", "method", "g_mps2", "thresholds", "collect_s", "write", "verify"}) {
    EXPECT_TRUE(names.contains(f)) << "StartSession." << f;
  }
}

TEST(InterfaceFile, DeclaresTypedErrors) {
  const auto idl = parsed();
  for (const char* e : {"DeviceNotFound", "SessionNotFound", "InvalidParameter", "PermissionDenied", "DeviceBusy",
                        "WriteFailed", "VerifyFailed", "MessageTooLarge", "ProtocolError", "InternalError"}) {
    EXPECT_TRUE(idl.errors.contains(e)) << e;
  }
}

TEST(InterfaceFile, EventsCarrySessionSeqStateAndStructuredPrompts) {
  const auto idl = parsed();
  const auto event = field_names(idl.structs.at("Event"));
  for (const char* f : {"session", "seq", "state", "type", "prompt", "retry"}) {
    EXPECT_TRUE(event.contains(f)) << "Event." << f;
  }
  const auto prompt = field_names(idl.structs.at("Prompt"));
  for (const char* f : {"pose_index", "pose_count", "target_gravity", "label", "stillness", "progress"}) {
    EXPECT_TRUE(prompt.contains(f)) << "Prompt." << f;
  }
  EXPECT_TRUE(field_names(idl.structs.at("Retry")).contains("reason"));
  const auto stats = field_names(idl.structs.at("DeviceStats"));
  for (const char* f : {"samples_received", "sequence_gaps", "ring_overruns", "frames_rejected"}) {
    EXPECT_TRUE(stats.contains(f)) << "DeviceStats." << f;
  }
  const auto outcome = field_names(idl.structs.at("DeviceOutcome"));
  for (const char* f : {"id", "serial", "result", "written", "verified", "generation", "error"}) {
    EXPECT_TRUE(outcome.contains(f)) << "DeviceOutcome." << f;
  }
}

TEST(InterfaceFile, CompiledInTextIsTheFile) {
  EXPECT_EQ(std::string(control::calibd_interface_idl()), read_file(kIdlPath))
      << "rebuild: the compiled-in interface text is stale";
}

class Service : public ::testing::Test {
 protected:
  void SetUp() override { ASSERT_TRUE(server_.start()); }
  TestServer server_;
};

TEST_F(Service, GetInfoListsInterfaces) {
  auto client = server_.connect();
  auto r = client.call("org.varlink.service.GetInfo", json::object(), 2000);
  ASSERT_TRUE(r) << r.error().message;
  ASSERT_TRUE(r->error.empty()) << r->error;
  EXPECT_EQ(r->parameters.at("vendor"), "calibd");
  for (const char* key : {"product", "version", "url"}) EXPECT_TRUE(r->parameters.at(key).is_string());
  const auto ifaces = r->parameters.at("interfaces").get<std::vector<std::string>>();
  EXPECT_NE(std::find(ifaces.begin(), ifaces.end(), "io.calibd"), ifaces.end());
  EXPECT_NE(std::find(ifaces.begin(), ifaces.end(), "org.varlink.service"), ifaces.end());
}

TEST_F(Service, GetInterfaceDescriptionReturnsTheFileText) {
  auto client = server_.connect();
  auto r = client.call("org.varlink.service.GetInterfaceDescription", {{"interface", "io.calibd"}}, 2000);
  ASSERT_TRUE(r);
  ASSERT_TRUE(r->error.empty()) << r->error;
  EXPECT_EQ(r->parameters.at("description").get<std::string>(), read_file(kIdlPath));
  auto svc = client.call("org.varlink.service.GetInterfaceDescription", {{"interface", "org.varlink.service"}}, 2000);
  ASSERT_TRUE(svc);
  EXPECT_NO_THROW(IdlParser(svc->parameters.at("description").get<std::string>()).parse());
}

TEST_F(Service, UnknownInterfaceAndMissingParameterAreTypedErrors) {
  auto client = server_.connect();
  auto r = client.call("org.varlink.service.GetInterfaceDescription", {{"interface", "no.such"}}, 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "org.varlink.service.InterfaceNotFound");
  EXPECT_EQ(r->parameters.at("interface"), "no.such");
  r = client.call("org.varlink.service.GetInterfaceDescription", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "org.varlink.service.InvalidParameter");
  EXPECT_EQ(r->parameters.at("parameter"), "interface");
}

TEST_F(Service, UnknownMethodIsMethodNotFoundAndConnectionStaysUsable) {
  auto client = server_.connect();
  auto r = client.call("io.calibd.NoSuchMethod", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "org.varlink.service.MethodNotFound");
  EXPECT_EQ(r->parameters.at("method"), "io.calibd.NoSuchMethod");
  r = client.call("com.example.Nope", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "org.varlink.service.InterfaceNotFound");
  r = client.call("test.echo.Echo", {{"value", 42}}, 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->parameters.at("value"), 42);
}

TEST_F(Service, HandlerExceptionBecomesInternalErrorForThatCallOnly) {
  auto client = server_.connect();
  auto r = client.call("test.echo.Throw", json::object(), 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->error, "io.calibd.InternalError");
  EXPECT_EQ(r->parameters.at("message"), "handler bug");
  r = client.call("test.echo.Echo", {{"value", "still here"}}, 2000);
  ASSERT_TRUE(r);
  EXPECT_EQ(r->parameters.at("value"), "still here");
}

}  // namespace
}  // namespace calib::contract

namespace calib::contract {
namespace {

TEST(InterfaceValidator, AcceptsConformingAndRejectsBrokenValues) {
  const auto idl = parsed();
  json stats{{"samples_received", 1},
             {"sequence_gaps", 0},
             {"ring_overruns", 0},
             {"frames_rejected", 0},
             {"bytes_discarded", 0}};
  EXPECT_EQ(validate_json(idl, stats, "DeviceStats"), "");
  stats["sequence_gaps"] = 0.5;
  EXPECT_NE(validate_json(idl, stats, "DeviceStats"), "");
  stats.erase("sequence_gaps");
  EXPECT_NE(validate_json(idl, stats, "DeviceStats"), "");
  EXPECT_EQ(validate_json(idl, "done", "SessionState"), "");
  EXPECT_NE(validate_json(idl, "exploded", "SessionState"), "");
  EXPECT_EQ(validate_json(idl, nullptr, "?Calibration"), "");
  EXPECT_NE(validate_json(idl, nullptr, "Calibration"), "");
  EXPECT_EQ(validate_error(idl, "io.calibd.DeviceNotFound", {{"id", "x"}}), "");
  EXPECT_NE(validate_error(idl, "io.calibd.NoSuchError", json::object()), "");
  EXPECT_NE(validate_error(idl, "io.calibd.SessionNotFound", json::object()), "");
  EXPECT_EQ(validate_reply(idl, "ListDevices", {{"devices", json::array()}}), "");
  EXPECT_NE(validate_reply(idl, "ListDevices", json::object()), "");
}

}  // namespace
}  // namespace calib::contract
