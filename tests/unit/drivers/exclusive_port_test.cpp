// SPDX-License-Identifier: MIT
// Exclusive serial ports: a second open of a port that is already open (by this process or
// another daemon) fails with kBusy and "port already in use" naming the port, whether or not
// the caller is root (the flock holds for root, TIOCEXCL does not); the port is free again
// after close.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <sys/file.h>
#include <unistd.h>

#include "calib/drivers/registry.hpp"
#include "calib/drivers/transport.hpp"
#include "test_util.hpp"

namespace calib::drivers {
namespace {

TEST(ExclusivePort, SecondOpenOfOnePtyIsRefusedByName) {
  testing::Pty pty;
  auto first = make_serial_transport(pty.slave_path);
  ASSERT_TRUE(first->open());
  auto second = make_serial_transport(pty.slave_path);
  auto r = second->open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kBusy);
  EXPECT_NE(r.error().message.find("port already in use"), std::string::npos) << r.error().message;
  EXPECT_NE(r.error().message.find(pty.slave_path), std::string::npos) << r.error().message;
  EXPECT_FALSE(second->is_open());

  first->close();
  EXPECT_TRUE(second->open()) << "the port is free again after close";
}

TEST(ExclusivePort, AnotherProgramsLockIsHonouredAndOpenDeviceNamesTheSpec) {
  testing::Pty pty;
  const int other = ::open(pty.slave_path.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);  // e.g. another daemon
  ASSERT_GE(other, 0);
  ASSERT_EQ(::flock(other, LOCK_EX | LOCK_NB), 0);
  auto dev = open_device(*parse_device_spec(pty.slave_path));
  ASSERT_FALSE(dev);
  EXPECT_EQ(dev.error().code, ErrorCode::kBusy);
  EXPECT_EQ(dev.error().message.rfind(pty.slave_path, 0), 0U) << dev.error().message;
  EXPECT_NE(dev.error().message.find("port already in use"), std::string::npos) << dev.error().message;
  ::close(other);
}

}  // namespace
}  // namespace calib::drivers
