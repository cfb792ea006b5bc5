// SPDX-License-Identifier: MIT
// The names the daemon puts on the socket, checked against proto/control/io.calibd.varlink:
// the generated error constants (and the varlink server's own io.calibd errors), the event
// types and the session states — both directions for the enums.
#include <gtest/gtest.h>

#include <algorithm>
#include <fstream>
#include <regex>
#include <set>
#include <sstream>
#include <string>

#include "calib/service/idl_errors.hpp"
#include "calib/session/session_events.hpp"
#include "calib/session/session_types.hpp"
#include "test_paths.hpp"
#include "varlink_server.hpp"

namespace {

std::string idl_text() {
  std::ifstream in(calib::test::source_dir() + "/proto/control/io.calibd.varlink");
  std::stringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

// The members of `type NAME ( a, b, ... )`, one per line, comments dropped.
std::set<std::string> enum_members(const std::string& idl, const std::string& name) {
  const auto start = idl.find("type " + name + " (");
  EXPECT_NE(start, std::string::npos) << name;
  std::istringstream body(idl.substr(start));
  std::set<std::string> out;
  std::string line;
  std::getline(body, line);  // "type NAME ("
  while (std::getline(body, line)) {
    line = line.substr(0, line.find('#'));
    std::erase_if(line, [](char c) { return c == ' ' || c == ','; });
    if (line.starts_with(")")) break;
    if (!line.empty()) out.insert(line);
  }
  return out;
}

std::set<std::string> idl_errors_declared(const std::string& idl) {
  std::set<std::string> out;
  const std::regex re(R"(^error ([A-Za-z]+) \()", std::regex::multiline);
  for (auto it = std::sregex_iterator(idl.begin(), idl.end(), re); it != std::sregex_iterator(); ++it) {
    out.insert("io.calibd." + (*it)[1].str());
  }
  return out;
}

}  // namespace

TEST(IdlNames, ErrorConstantsAreExactlyTheInterfaceErrors) {
  const auto declared = idl_errors_declared(idl_text());
  std::set<std::string> generated(calib::service::idl_errors::kAll.begin(), calib::service::idl_errors::kAll.end());
  EXPECT_EQ(generated, declared);
  EXPECT_GE(declared.size(), 10U);
  for (const char* name :
       {calib::control::kErrPermissionDenied, calib::control::kErrMessageTooLarge, calib::control::kErrProtocolError}) {
    EXPECT_TRUE(declared.contains(name)) << name;
  }
}

TEST(IdlNames, EventTypesMatchTheInterfaceEnum) {
  const auto members = enum_members(idl_text(), "EventType");
  std::set<std::string> ours;
  for (int t = 0; t <= static_cast<int>(calib::session::EventType::kFinished); ++t) {
    ours.insert(std::string(calib::session::event_type_name(static_cast<calib::session::EventType>(t))));
  }
  EXPECT_EQ(ours, members);
}

TEST(IdlNames, SessionStatesMatchTheInterfaceEnum) {
  const auto members = enum_members(idl_text(), "SessionState");
  std::set<std::string> ours;
  for (int s = 0; s <= static_cast<int>(calib::session::SessionState::kFailed); ++s) {
    ours.insert(std::string(calib::session::state_name(static_cast<calib::session::SessionState>(s))));
  }
  EXPECT_EQ(ours, members);
}
