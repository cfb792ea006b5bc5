// SPDX-License-Identifier: MIT
// Serial and fd transports against real ptys and socketpairs: raw mode, partial reads,
// write deadlines, hang-up reported as kDeviceGone, and no fd leak over 1000 open/close cycles.
#include "calib/drivers/transport.hpp"

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <array>
#include <cstring>
#include <vector>

#include "test_util.hpp"

namespace calib::drivers {
namespace {

using testing::Pty;

std::vector<std::uint8_t> read_for(Transport& t, std::size_t want, int timeout_ms) {
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 256> buf{};
  while (got.size() < want) {
    auto ready = wait_readable(t, -1, timeout_ms);
    if (!ready || !*ready) break;
    auto n = t.read(buf);
    if (!n) break;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(*n));
  }
  return got;
}

TEST(SerialTransport, PtyRoundTripInRawMode) {
  Pty pty;
  ASSERT_GE(pty.master, 0);
  auto t = make_serial_transport(pty.slave_path, {.baud = 921600});
  ASSERT_TRUE(t->open()) << pty.slave_path;
  // Bytes a cooked tty would mangle: NUL, CR, LF, ^C, ^D, XON/XOFF.
  const std::vector<std::uint8_t> payload = {0x00, 0x0D, 0x0A, 0x03, 0x04, 0x11, 0x13, 0xFF};
  ASSERT_EQ(::write(pty.master, payload.data(), payload.size()), static_cast<ssize_t>(payload.size()));
  EXPECT_EQ(read_for(*t, payload.size(), 1000), payload);

  ASSERT_TRUE(t->write(payload, 1000));
  std::array<std::uint8_t, 16> back{};
  pollfd pfd{pty.master, POLLIN, 0};
  ASSERT_EQ(::poll(&pfd, 1, 1000), 1);
  ASSERT_EQ(::read(pty.master, back.data(), back.size()), static_cast<ssize_t>(payload.size()));
  EXPECT_EQ(0, std::memcmp(back.data(), payload.data(), payload.size()));
}

TEST(SerialTransport, ReadIsNonBlockingAndPartial) {
  Pty pty;
  auto t = make_serial_transport(pty.slave_path);
  ASSERT_TRUE(t->open());
  std::array<std::uint8_t, 4> small{};
  auto empty = t->read(small);
  ASSERT_TRUE(empty);
  EXPECT_EQ(*empty, 0U);
  const char* text = "0123456789";
  ASSERT_EQ(::write(pty.master, text, 10), 10);
  auto got = read_for(*t, 10, 1000);  // arrives in reads of at most 4 bytes
  EXPECT_EQ(std::string(got.begin(), got.end()), "0123456789");
}

TEST(SerialTransport, MasterCloseReportsGone) {
  Pty pty;
  auto t = make_serial_transport(pty.slave_path);
  ASSERT_TRUE(t->open());
  pty.close_master();
  std::array<std::uint8_t, 16> buf{};
  Result<std::size_t> r = std::size_t{0};
  for (int i = 0; i < 100 && r; ++i) {
    auto ready = wait_readable(*t, -1, 100);
    ASSERT_TRUE(ready);
    r = t->read(buf);
  }
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone) << r.error().message;
  const std::array<std::uint8_t, 1> one{1};
  auto w = t->write(one, 100);
  ASSERT_FALSE(w);
  EXPECT_EQ(w.error().code, ErrorCode::kDeviceGone) << w.error().message;
}

TEST(SerialTransport, MissingPathIsNotFound) {
  auto t = make_serial_transport("/nonexistent/ttyACM9");
  auto r = t->open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
  EXPECT_FALSE(t->is_open());
}

TEST(SerialTransport, NonTtyIsRejected) {
  testing::TempDir dir;
  const auto file = dir.path / "plain";
  {
    FILE* f = std::fopen(file.c_str(), "w");
    std::fclose(f);
  }
  auto t = make_serial_transport(file.string());
  auto r = t->open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST(SerialTransport, UnsupportedBaudIsAnError) {
  Pty pty;
  auto t = make_serial_transport(pty.slave_path, {.baud = 12345});
  auto r = t->open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
}

TEST(SerialTransport, ThousandOpenCloseCyclesLeakNoFd) {
  Pty pty;
  auto t = make_serial_transport(pty.slave_path);
  const int before = testing::count_open_fds();
  for (int i = 0; i < 1000; ++i) {
    ASSERT_TRUE(t->open());
    t->close();
  }
  for (int i = 0; i < 1000; ++i) {  // and through construction/destruction
    auto t2 = make_serial_transport(pty.slave_path);
    ASSERT_TRUE(t2->open());
  }
  EXPECT_EQ(testing::count_open_fds(), before);
}

TEST(FdTransport, SocketpairPartialReadsAndEof) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  auto t = make_fd_transport(sv[0], "sock");
  ASSERT_TRUE(t->open());
  ASSERT_EQ(::write(sv[1], "abc", 3), 3);
  ASSERT_EQ(::write(sv[1], "defg", 4), 4);
  auto got = read_for(*t, 7, 1000);
  EXPECT_EQ(std::string(got.begin(), got.end()), "abcdefg");
  ::close(sv[1]);
  auto ready = wait_readable(*t, -1, 1000);
  ASSERT_TRUE(ready && *ready);
  std::array<std::uint8_t, 8> buf{};
  auto r = t->read(buf);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone);
}

TEST(FdTransport, WriteDeadlineWhenPeerDoesNotRead) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  auto t = make_fd_transport(sv[0], "sock");
  std::vector<std::uint8_t> big(8 << 20, 0x55);  // larger than any socket buffer
  auto r = t->write(big, 50);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  ::close(sv[1]);
}

TEST(FdTransport, WakeFdInterruptsWait) {
  int sv[2];
  ASSERT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, sv), 0);
  int wake[2];
  ASSERT_EQ(::pipe(wake), 0);
  auto t = make_fd_transport(sv[0], "sock");
  ASSERT_EQ(::write(wake[1], "x", 1), 1);
  auto r = wait_readable(*t, wake[0], 5000);
  ASSERT_TRUE(r);
  EXPECT_FALSE(*r);
  ::close(wake[0]);
  ::close(wake[1]);
  ::close(sv[1]);
}

}  // namespace
}  // namespace calib::drivers
