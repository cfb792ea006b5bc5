// SPDX-License-Identifier: MIT
// The probe chain on real ptys: a text stream is identified while listening, without a byte
// written to it; a calibd-wire peer by its query; a silent port and a garbage source are
// reported unidentified within the chain's bound; claimed families go first.
#include "calib/drivers/probe_chain.hpp"

#include <gtest/gtest.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <thread>

#include "calib/drivers/registry.hpp"
#include "fake_wire_peer.hpp"
#include "test_util.hpp"

namespace calib::drivers {
namespace {

using Clock = std::chrono::steady_clock;

// Writes `line` every `period_ms` on the master and records whether anything came back.
class Talker {
 public:
  Talker(int fd, std::string line, int period_ms)
      : fd_(fd), line_(std::move(line)), period_ms_(period_ms), thread_([this] { run(); }) {}
  ~Talker() {
    stop_.store(true);
    thread_.join();
  }
  std::size_t bytes_received() const { return received_.load(); }

 private:
  void run() {
    while (!stop_.load()) {
      [[maybe_unused]] auto w = ::write(fd_, line_.data(), line_.size());
      pollfd pfd{fd_, POLLIN, 0};
      if (::poll(&pfd, 1, period_ms_) > 0 && (pfd.revents & POLLIN) != 0) {
        char buf[256];
        const ssize_t n = ::read(fd_, buf, sizeof buf);
        if (n > 0) received_.fetch_add(static_cast<std::size_t>(n));
      }
    }
  }
  int fd_;
  std::string line_;
  int period_ms_;
  std::atomic<bool> stop_{false};
  std::atomic<std::size_t> received_{0};
  std::thread thread_;
};

// Upper bound of one chain over the built-in families, from their descriptors.
int chain_bound_ms() {
  int listen = 0;
  int queries = 0;
  for (const auto* f : device_families()) {
    if (f->probe.listens()) listen = std::max(listen, f->probe.listen_ms);
    if (f->probe.queries()) queries += f->probe.query_ms;
  }
  return listen + queries;
}

int elapsed_ms(Clock::time_point t0) {
  return static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count());
}

TEST(ProbeChain, TextStreamIsIdentifiedByListeningWithoutAWrite) {
  testing::Pty pty;
  Talker talker(pty.master, "0.01,-0.02,0.98\n", 10);
  auto t = make_serial_transport(pty.slave_path);
  ASSERT_TRUE(t->open());
  const Identification id = identify_port(*t, device_families(), {pty.slave_path});
  ASSERT_NE(id.family, nullptr) << id.summary();
  EXPECT_EQ(id.family->name, "text-stream");
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  EXPECT_EQ(talker.bytes_received(), 0U) << "the chain wrote to a device before identifying it";
}

TEST(ProbeChain, WirePeerIsIdentifiedByItsQuery) {
  testing::Pty pty;
  testing::FakeWirePeer peer(::dup(pty.master), {});
  auto t = make_serial_transport(pty.slave_path);
  ASSERT_TRUE(t->open());
  const Identification id = identify_port(*t, device_families(), {pty.slave_path});
  ASSERT_NE(id.family, nullptr) << id.summary();
  EXPECT_EQ(id.family->name, "calibd-wire");
  // Every listener first (no match), then the first query is calibd-wire's.
  ASSERT_GE(id.attempts.size(), 2U);
  for (std::size_t i = 0; i + 1 < id.attempts.size(); ++i) EXPECT_EQ(id.attempts[i].outcome, "no match");
  EXPECT_EQ(id.attempts[id.attempts.size() - 2].family, "text-stream");  // the last listener
  EXPECT_EQ(id.attempts.back().family, "calibd-wire");
}

TEST(ProbeChain, SilentAndGarbagePortsAreUnidentifiedInBoundedTime) {
  for (const bool garbage : {false, true}) {
    testing::Pty pty;
    std::unique_ptr<Talker> noise;
    if (garbage) noise = std::make_unique<Talker>(pty.master, std::string("\x7f\x13\xa5junk\x01\x02", 9), 5);
    auto t = make_serial_transport(pty.slave_path);
    ASSERT_TRUE(t->open());
    const auto t0 = Clock::now();
    const Identification id = identify_port(*t, device_families(), {pty.slave_path});
    const int took = elapsed_ms(t0);
    EXPECT_EQ(id.family, nullptr) << id.summary();
    EXPECT_FALSE(id.gone);
    EXPECT_LE(took, chain_bound_ms() + 200) << (garbage ? "garbage" : "silent");
    EXPECT_NE(id.summary().find("calibd-wire: no match"), std::string::npos) << id.summary();
    if (garbage) {
      EXPECT_GT(id.attempts[0].bytes, 0U);
    }
  }
}

TEST(ProbeChain, FamilyAutoRunsTheChainForANamedSpec) {
  testing::Pty wire_pty;
  testing::FakeWirePeer peer(::dup(wire_pty.master), {});
  auto wire = open_device(*parse_device_spec(wire_pty.slave_path + "?family=auto"));
  ASSERT_TRUE(wire) << wire.error().message;
  EXPECT_EQ((*wire)->identity().family, "calibd-wire");

  testing::Pty text_pty;
  Talker talker(text_pty.master, "0,0,1\n", 10);
  auto text = open_device(*parse_device_spec(text_pty.slave_path + "?family=auto&serial=LAB-1"));
  ASSERT_TRUE(text) << text.error().message;
  EXPECT_EQ((*text)->identity().family, "text-stream");
  EXPECT_EQ((*text)->identity().serial, "LAB-1");

  testing::Pty silent;
  auto none = open_device(*parse_device_spec(silent.slave_path + "?family=auto"));
  ASSERT_FALSE(none);
  EXPECT_EQ(none.error().code, ErrorCode::kNotFound);
  EXPECT_NE(none.error().message.find("unidentified device"), std::string::npos) << none.error().message;
}

TEST(ProbeChain, ClaimedFamiliesGoFirstListenersBeforeQueries) {
  const std::array<UsbId, 1> ids = {{{0x1234, 0}}};
  const std::array<std::string_view, 1> patterns = {"/dev/serial/by-id/usb-Acme_*"};
  auto yes = [](std::span<const std::uint8_t>) { return true; };
  auto q = [](std::span<std::uint8_t>) -> std::size_t { return 0; };
  const ProbeSpec query{.query = q, .reply_match = yes, .query_ms = 10};
  const ProbeSpec listen{.listen_match = yes, .listen_ms = 10};
  const ProbeSpec both{.listen_match = yes, .listen_ms = 10, .query = q, .reply_match = yes, .query_ms = 10};
  FamilyDescriptor q1{.name = "q1", .probe = query};
  FamilyDescriptor q2{.name = "q2", .usb_ids = ids, .probe = query};
  FamilyDescriptor l1{.name = "l1", .probe = listen};
  FamilyDescriptor l2{.name = "l2", .port_patterns = patterns, .probe = listen};
  FamilyDescriptor b1{.name = "b1", .probe = both};
  FamilyDescriptor none{.name = "none"};
  const std::array<const FamilyDescriptor*, 6> list = {&q1, &q2, &l1, &l2, &b1, &none};
  auto names = [](const ProbeOrder& o) {
    std::string s;
    for (const auto* f : o.listeners) s += std::string(f->name) + " ";
    s += "| ";
    for (const auto* f : o.queriers) s += std::string(f->name) + " ";
    return s;
  };
  EXPECT_EQ(names(probe_order(list, {"/dev/ttyACM0"})), "l1 l2 b1 | q1 q2 b1 ");
  EXPECT_EQ(names(probe_order(list, {"/dev/serial/by-id/usb-Acme_IMU_7-if00", 0x1234, 0x0001})),
            "l2 l1 b1 | q2 q1 b1 ");
}

}  // namespace
}  // namespace calib::drivers
