// SPDX-License-Identifier: MIT
// Contract: the server's framing and flow rules. Malformed, unterminated and oversize
// messages get a typed error or a disconnect, never a crash; pipelined calls are answered
// in order; "more" streams set "continues"; "oneway" calls get no reply; a client that
// stops reading is dropped while others are served.
#include <sys/stat.h>

#include "test_server.hpp"

namespace calib::contract {
namespace {

std::vector<json> split_messages(const std::string& bytes) {
  std::vector<json> out;
  std::size_t start = 0;
  for (std::size_t nul; (nul = bytes.find('\0', start)) != std::string::npos; start = nul + 1) {
    out.push_back(json::parse(bytes.substr(start, nul - start)));
  }
  return out;
}

void expect_alive(TestServer& server) {
  auto client = server.connect();
  auto r = client.call("org.varlink.service.GetInfo", json::object(), 2000);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->error.empty());
}

// Sends `bytes`, then expects exactly one error reply named `error` followed by EOF.
void expect_error_then_close(TestServer& server, std::string_view bytes, const std::string& error) {
  RawSocket raw(server.socket_path());
  raw.write_all(bytes);
  bool eof = false;
  const auto messages = split_messages(raw.read_until_eof(eof));
  EXPECT_TRUE(eof) << "server kept the connection open";
  ASSERT_EQ(messages.size(), 1u);
  EXPECT_EQ(messages[0].at("error"), error);
  expect_alive(server);
}

class Framing : public ::testing::Test {
 protected:
  static control::ServerOptions options() {
    control::ServerOptions o;
    o.max_message_bytes = 4096;
    o.max_queued_bytes_per_client = 256 * 1024;
    return o;
  }
  void SetUp() override { ASSERT_TRUE(server_.start()); }
  TestServer server_{options()};
};

TEST_F(Framing, MalformedJsonIsProtocolErrorThenClose) {
  expect_error_then_close(server_, std::string_view("{not json\0", 10), "io.calibd.ProtocolError");
}

TEST_F(Framing, NonObjectIsProtocolErrorThenClose) {
  expect_error_then_close(server_, std::string_view("[1,2,3]\0", 8), "io.calibd.ProtocolError");
  expect_error_then_close(server_, std::string_view("\"GetInfo\"\0", 10), "io.calibd.ProtocolError");
}

TEST_F(Framing, CallWithoutMethodOrWithBadParametersIsProtocolError) {
  expect_error_then_close(server_, std::string_view("{\"parameters\":{}}\0", 18), "io.calibd.ProtocolError");
  const std::string bad_params = std::string(R"({"method":"test.echo.Echo","parameters":[1]})") + '\0';
  expect_error_then_close(server_, bad_params, "io.calibd.ProtocolError");
}

TEST_F(Framing, OversizeUnterminatedMessageIsRefusedThenClosed) {
  std::string big = R"({"method":"test.echo.Echo","parameters":{"value":")" + std::string(10000, 'a');
  expect_error_then_close(server_, big, "io.calibd.MessageTooLarge");
}

TEST_F(Framing, OversizeCompleteMessageIsRefusedThenClosed) {
  std::string big = R"({"method":"test.echo.Echo","parameters":{"value":")" + std::string(5000, 'a') + "\"}}";
  big.push_back('\0');
  expect_error_then_close(server_, big, "io.calibd.MessageTooLarge");
}

TEST_F(Framing, MissingNulGetsNoReplyAndEofClosesQuietly) {
  RawSocket raw(server_.socket_path());
  raw.write_all(R"({"method":"org.varlink.service.GetInfo"})");
  raw.shutdown_write();
  bool eof = false;
  EXPECT_EQ(raw.read_until_eof(eof), "");
  EXPECT_TRUE(eof);
  expect_alive(server_);
}

TEST_F(Framing, MessageSplitAcrossWritesAndSeveralInOneWrite) {
  RawSocket raw(server_.socket_path());
  const std::string a = std::string(R"({"method":"test.echo.Echo","parameters":{"value":1}})") + '\0';
  const std::string b = std::string(R"({"method":"test.echo.Echo","parameters":{"value":2}})") + '\0';
  for (char c : a) {  // byte by byte
    raw.write_all(std::string_view(&c, 1));
  }
  raw.write_all(b + b);
  raw.shutdown_write();
  bool eof = false;
  const auto msgs = split_messages(raw.read_until_eof(eof));
  ASSERT_EQ(msgs.size(), 3u);
  EXPECT_EQ(msgs[0]["parameters"]["value"], 1);
  EXPECT_EQ(msgs[1]["parameters"]["value"], 2);
  EXPECT_EQ(msgs[2]["parameters"]["value"], 2);
}

TEST_F(Framing, PipelinedCallsAreAnsweredInOrderAndOnewayGetsNoReply) {
  RawSocket raw(server_.socket_path());
  std::string batch;
  auto add = [&batch](const json& call) {
    batch += call.dump();
    batch.push_back('\0');
  };
  add({{"method", "test.echo.Slow"}, {"parameters", {{"delay_ms", 80}, {"value", "a"}}}});
  add({{"method", "test.echo.Echo"}, {"parameters", {{"value", "b"}}}});
  add({{"method", "test.echo.Echo"}, {"parameters", {{"value", "oneway"}}}, {"oneway", true}});
  add({{"method", "test.echo.Slow"}, {"parameters", {{"delay_ms", 5}, {"value", "c"}}}});
  add({{"method", "test.echo.Stream"}, {"parameters", {{"count", 2}}}, {"more", true}});
  add({{"method", "test.echo.Echo"}, {"parameters", {{"value", "d"}}}});
  raw.write_all(batch);
  raw.shutdown_write();
  bool eof = false;
  const auto msgs = split_messages(raw.read_until_eof(eof));
  ASSERT_EQ(msgs.size(), 6u);
  EXPECT_EQ(msgs[0]["parameters"]["value"], "a");
  EXPECT_EQ(msgs[1]["parameters"]["value"], "b");
  EXPECT_EQ(msgs[2]["parameters"]["value"], "c");
  EXPECT_EQ(msgs[3]["parameters"]["index"], 0);
  EXPECT_EQ(msgs[3].value("continues", false), true);
  EXPECT_EQ(msgs[4]["parameters"]["index"], 1);
  EXPECT_FALSE(msgs[4].contains("continues"));
  EXPECT_EQ(msgs[5]["parameters"]["value"], "d");
  EXPECT_TRUE(eof);
}

TEST_F(Framing, MoreStreamSetsContinuesUntilTheLastReply) {
  auto client = server_.connect();
  ASSERT_TRUE(client.send("test.echo.Stream", {{"count", 5}}, /*more=*/true));
  for (int i = 0; i < 5; ++i) {
    auto m = client.receive(2000);
    ASSERT_TRUE(m) << m.error().message;
    EXPECT_EQ(m->parameters.at("index"), i);
    EXPECT_EQ(m->continues, i < 4) << i;
  }
  // Without "more" the same method answers once.
  auto single = client.call("test.echo.Stream", {{"count", 5}}, 2000);
  ASSERT_TRUE(single);
  EXPECT_FALSE(single->continues);
  auto next = client.call("test.echo.Echo", {{"value", 7}}, 2000);
  ASSERT_TRUE(next);
  EXPECT_EQ(next->parameters.at("value"), 7);
}

TEST_F(Framing, ClientThatStopsReadingIsDroppedAndOthersAreServed) {
  RawSocket slow(server_.socket_path());
  const int small = 4096;
  ::setsockopt(slow.fd(), SOL_SOCKET, SO_RCVBUF, &small, sizeof small);
  slow.write_all(std::string(R"({"method":"test.echo.Flood","more":true})") + '\0');
  // Meanwhile another client is answered promptly.
  auto other = server_.connect();
  for (int i = 0; i < 5; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    auto r = other.call("test.echo.Echo", {{"value", i}}, 2000);
    ASSERT_TRUE(r) << r.error().message;
    EXPECT_EQ(r->parameters.at("value"), i);
    EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(1));
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
  while (server_.flood_closed_.load() == 0 && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  EXPECT_EQ(server_.flood_closed_.load(), 1) << "the stalled client was never dropped";
  EXPECT_EQ(server_.on_loop([&] { return server_.server().stats().clients_dropped_slow; }), 1u);
  // The dropped peer sees EOF after whatever was in flight.
  bool eof = false;
  while (!eof) {
    std::string got = slow.read_until_eof(eof);
    if (got.empty() && !eof) break;
  }
  EXPECT_TRUE(eof);
  expect_alive(server_);
}

TEST_F(Framing, ManyPipelinedCallsBeyondTheReadLimitAreAllAnsweredInOrder) {
  RawSocket raw(server_.socket_path());
  std::string batch;
  constexpr int kCalls = 300;  // well over max_pipelined_calls (64): reading pauses and resumes
  for (int i = 0; i < kCalls; ++i) {
    batch +=
        json{{"method", i % 7 == 0 ? "test.echo.Thread" : "test.echo.Echo"}, {"parameters", {{"value", i}}}}.dump();
    batch.push_back('\0');
  }
  raw.write_all(batch);
  raw.shutdown_write();
  bool eof = false;
  std::string bytes;
  while (!eof) {
    std::string got = raw.read_until_eof(eof);
    if (got.empty() && !eof) break;
    bytes += got;
  }
  const auto msgs = split_messages(bytes);
  ASSERT_EQ(msgs.size(), static_cast<std::size_t>(kCalls));
  for (int i = 0; i < kCalls; ++i) EXPECT_EQ(msgs[static_cast<std::size_t>(i)]["parameters"]["value"], i);
}

TEST_F(Framing, ManyClientsConnectAndDisconnect) {
  for (int round = 0; round < 50; ++round) {
    auto c = server_.connect();
    auto r = c.call("test.echo.Echo", {{"value", round}}, 2000);
    ASSERT_TRUE(r);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(2);
  while (server_.on_loop([&] { return server_.server().client_count(); }) != 0 &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(server_.on_loop([&] { return server_.server().client_count(); }), 0u);
}

TEST_F(Framing, RandomGarbageNeverCrashesTheServer) {
  std::mt19937 rng(12345);
  for (int round = 0; round < 40; ++round) {
    RawSocket raw(server_.socket_path());
    std::string junk(static_cast<std::size_t>(rng() % 3000), '\0');
    for (auto& c : junk) c = static_cast<char>(rng() % 256);
    raw.write_all(junk);
    raw.shutdown_write();
    bool eof = false;
    raw.read_until_eof(eof);
    EXPECT_TRUE(eof) << "round " << round;
  }
  expect_alive(server_);
}

}  // namespace
}  // namespace calib::contract
