// SPDX-License-Identifier: MIT
// A session driven like a rig would, over the daemon's socket: Subscribe to its events and
// move the mock's rig to every prompt. Shared by the daemon sim tests.
#pragma once

#include <gtest/gtest.h>

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "sim_harness.hpp"

namespace calib::simtest {

// Drives a session like a rig would, over the daemon's socket: every prompt moves the rig.
struct InTestDriver {
  InTestDriver(const TempDir& d, std::string s) : dir(d), session(std::move(s)) {}
  const TempDir& dir;
  std::string session;
  std::unique_ptr<Varlink> events;
  std::unique_ptr<Rig> rig;
  std::uint64_t last_seq = 0;
  int pose_done = 0;
  std::vector<json> seen;

  bool subscribe() {
    events = std::make_unique<Varlink>(dir / "calibd.sock");
    return events->ok() && events->send("io.calibd.Subscribe", {{"session", session}, {"from_seq", last_seq}}, true);
  }
  bool connect_rig() {
    rig = std::make_unique<Rig>(dir / "rig.sock");
    return rig->ok();
  }
  std::string tail(std::size_t n = 8) const {
    std::string out;
    for (std::size_t i = seen.size() > n ? seen.size() - n : 0; i < seen.size(); ++i) out += seen[i].dump() + "\n";
    return out;
  }
  // Handles events until `stop` says so, the stream ends (true) or the timeout passes.
  bool run(const std::function<bool(const json&)>& stop, double timeout_s) {
    const auto deadline = Clock::now() + std::chrono::duration<double>(timeout_s);
    while (Clock::now() < deadline) {
      auto msg = events->receive(1.0);
      if (!msg) continue;
      if (msg->contains("error")) {
        ADD_FAILURE() << msg->dump();
        return false;
      }
      const json ev = (*msg)["parameters"]["event"];
      seen.push_back(ev);
      last_seq = ev["seq"].get<std::uint64_t>();
      const std::string type = ev["type"];
      if (type == "prompt" && rig) rig->move(ev["prompt"]["target_gravity"], 0.5);
      if (type == "pose_done") ++pose_done;
      if (type == "finished" || stop(ev)) return true;
    }
    return false;
  }
};

}  // namespace calib::simtest
