// SPDX-License-Identifier: MIT
// Device specs, the registry table, port scans over fake /dev and /sys trees, the serial
// de-duplication tracker, and hotplug end to end: in-test wire peers on ptys appear and
// disappear as symlinks in a temp dir; a second device with the same serial is ignored and a
// re-arrival is reported as a reconnection.
#include "calib/drivers/discovery.hpp"

#include <gtest/gtest.h>
#include <poll.h>

#include <chrono>
#include <filesystem>
#include <fstream>

#include "calib/drivers/registry.hpp"
#include "discovery/port_scan.hpp"
#include "fake_wire_peer.hpp"
#include "test_util.hpp"

namespace calib::drivers {
namespace {

namespace fs = std::filesystem;

TEST(DeviceSpec, ParsesEveryForm) {
  auto tty = parse_device_spec("/dev/ttyACM0");
  ASSERT_TRUE(tty);
  EXPECT_EQ(tty->kind, SpecKind::kTty);
  EXPECT_EQ(tty->path, "/dev/ttyACM0");

  auto opts = parse_device_spec("/tmp/imu0?baud=921600&rtscts=1");
  ASSERT_TRUE(opts);
  EXPECT_EQ(opts->option("baud"), "921600");
  EXPECT_EQ(opts->option("rtscts"), "1");

  auto usb = parse_device_spec("usb:1209:CA1B:SN-12");
  ASSERT_TRUE(usb);
  EXPECT_EQ(usb->kind, SpecKind::kUsb);
  EXPECT_EQ(usb->vendor_id, 0x1209);
  EXPECT_EQ(usb->product_id, 0xCA1B);
  EXPECT_EQ(usb->usb_serial, "SN-12");
  auto usb2 = parse_device_spec("usb:1209:ca1b");
  ASSERT_TRUE(usb2);
  EXPECT_TRUE(usb2->usb_serial.empty());

  auto hid = parse_device_spec("hid:/dev/hidraw3");
  ASSERT_TRUE(hid);
  EXPECT_EQ(hid->kind, SpecKind::kHid);
  EXPECT_EQ(hid->path, "/dev/hidraw3");

  auto text = parse_device_spec("text:/dev/ttyUSB1?units=mps2&serial=LAB-3&baud=115200");
  ASSERT_TRUE(text);
  EXPECT_EQ(text->kind, SpecKind::kText);
  EXPECT_EQ(text->option("units"), "mps2");
  EXPECT_EQ(text->option("serial"), "LAB-3");
}

TEST(DeviceSpec, RejectsMalformed) {
  for (const char* bad : {"", "ttyACM0", "usb:", "usb:12345:1", "usb:zz:1", "usb:1209",
                          "usb:1209:1:", "hid:", "text:", "/dev/x?baud", "/dev/x?bogus=1", "/dev/x?baud=1&baud=2"}) {
    auto r = parse_device_spec(bad);
    EXPECT_FALSE(r) << bad;
    if (!r) {
      EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument) << bad;
    }
  }
}

TEST(DeviceSpec, FormatRoundTrips) {
  for (const char* s : {"/dev/ttyACM0", "usb:1209:ca1b:SN-12", "hid:/dev/hidraw0", "text:/tmp/x?serial=S&units=g",
                        "./rel/imu?baud=9600"}) {
    auto a = parse_device_spec(s);
    ASSERT_TRUE(a) << s;
    auto b = parse_device_spec(format_device_spec(*a));
    ASSERT_TRUE(b) << format_device_spec(*a);
    EXPECT_EQ(*a, *b) << s;
  }
}

TEST(Registry, ExplicitTableAndOptionErrors) {
  ASSERT_EQ(device_families().size(), 5U);
  for (const char* name : {"calibd-wire", "mavlink", "x-imu3", "witmotion", "text-stream"}) {
    EXPECT_NE(find_family(name), nullptr) << name;
  }
  EXPECT_EQ(find_family("nope"), nullptr);
  auto unknown = open_device(*parse_device_spec("/dev/null?family=nope"));
  ASSERT_FALSE(unknown);
  EXPECT_EQ(unknown.error().code, ErrorCode::kInvalidArgument);
  auto bad_baud = open_device(*parse_device_spec("/dev/null?baud=fast"));
  ASSERT_FALSE(bad_baud);
  EXPECT_NE(bad_baud.error().message.find("baud"), std::string::npos);
  auto missing = open_device(*parse_device_spec("/nonexistent/tty"));
  ASSERT_FALSE(missing);
  EXPECT_EQ(missing.error().code, ErrorCode::kNotFound);
  auto no_usb = open_device(*parse_device_spec("usb:1209:ca1b"));
  ASSERT_FALSE(no_usb);  // no such USB device on this machine (or any without one plugged in)
}

// What the spec alone decides (check_device_spec): refused, never retried, by the daemon.
TEST(Registry, SpecsThatCanNeverOpenAreToldApartFromPortsThatMayAppear) {
  auto check = [](const char* text) { return check_device_spec(*parse_device_spec(text)); };
  const auto bad_unit = check("text:/nonexistent/imu?serial=A&units=count");
  ASSERT_FALSE(bad_unit);
  EXPECT_NE(bad_unit.error().message.find("units=count (expected counts, g or mps2)"), std::string::npos)
      << bad_unit.error().message;
  const auto no_serial = check("text:/nonexistent/imu");
  ASSERT_FALSE(no_serial);
  EXPECT_NE(no_serial.error().message.find("serial=..."), std::string::npos) << no_serial.error().message;
  const auto no_sensitivity = check("text:/nonexistent/imu?serial=A&units=counts");
  ASSERT_FALSE(no_sensitivity);
  EXPECT_NE(no_sensitivity.error().message.find("counts_per_g"), std::string::npos);
  EXPECT_FALSE(check("/dev/null?family=nope"));
  EXPECT_FALSE(check("/dev/null?baud=fast"));
  EXPECT_FALSE(check("/dev/null?rate=100"));  // a text-stream option on a calibd-wire port
  // Missing ports, a probe to come: nothing the spec says rules them out.
  EXPECT_TRUE(check("text:/nonexistent/imu?serial=A&units=counts&counts_per_g=16384"));
  EXPECT_TRUE(check("/nonexistent/tty"));
  EXPECT_TRUE(check("/nonexistent/tty?family=auto&rate=100"));
  EXPECT_TRUE(check("usb:1209:ca1b"));
  // open_device refuses the same specs with the same reason, before touching the port.
  const auto opened = open_device(*parse_device_spec("text:/dev/null"));
  ASSERT_FALSE(opened);
  EXPECT_EQ(opened.error().code, ErrorCode::kInvalidArgument);
  EXPECT_NE(opened.error().message.find("serial=..."), std::string::npos) << opened.error().message;
}

TEST(Registry, OpensWireDeviceOnPtyAndTextFromFile) {
  testing::Pty pty;
  testing::FakeWirePeer peer(::dup(pty.master), {});
  auto dev = open_device(*parse_device_spec(pty.slave_path + "?baud=921600"));
  ASSERT_TRUE(dev) << dev.error().message;
  EXPECT_EQ((*dev)->identity().serial, "FAKE-0001");

  testing::TempDir dir;
  const fs::path rec = dir.path / "rec.txt";
  std::ofstream(rec) << "# t,ax,ay,az\n0.0,0,0,9.80665\n0.01,0,0,9.80665\n";
  auto text = open_device(*parse_device_spec("text:" + rec.string() + "?units=mps2&serial=REC-1&rate=100"));
  ASSERT_TRUE(text) << text.error().message;
  EXPECT_EQ((*text)->identity().serial, "REC-1");
  EXPECT_EQ((*text)->capabilities().rate_hz, 100U);
  auto no_serial = open_device(*parse_device_spec("text:" + rec.string()));
  ASSERT_FALSE(no_serial);
  EXPECT_EQ(no_serial.error().code, ErrorCode::kInvalidArgument);
}

TEST(PortScan, FakeDevAndSysTrees) {
  testing::TempDir root;
  DiscoveryRoots roots{root.path / "dev", root.path / "sys"};
  fs::create_directories(roots.dev / "serial" / "by-id");
  fs::create_directories(roots.sys / "class" / "tty" / "ttyACM0" / "device");
  fs::create_directories(roots.sys / "class" / "tty" / "ttyUSB0" / "device");
  fs::create_directories(roots.sys / "class" / "tty" / "tty5");              // virtual console: no device link
  fs::create_directories(roots.sys / "class" / "tty" / "ttyS0" / "device");  // on-board UART: spec only
  for (const char* n : {"ttyACM0", "ttyUSB0", "ttyS0", "tty5", "hidraw0", "null"}) std::ofstream(roots.dev / n) << "";
  fs::create_symlink("../../ttyUSB0", roots.dev / "serial" / "by-id" / "usb-FTDI_FT232R_USB_UART_A10KZP3X-if00-port0");
  fs::create_symlink("../../gone", roots.dev / "serial" / "by-id" / "usb-dangling_X_Y-if00");

  auto ports = enumerate_serial_ports(roots);
  ASSERT_EQ(ports.size(), 2U);  // ttyUSB0 once (by-id name preferred), ttyACM0; not tty5, ttyS0
  EXPECT_NE(ports[0].spec.find("by-id"), std::string::npos);
  EXPECT_EQ(ports[0].serial_hint, "A10KZP3X");
  EXPECT_EQ(ports[1].spec, (roots.dev / "ttyACM0").string());
  auto hid = enumerate_hidraw(roots);
  ASSERT_EQ(hid.size(), 1U);
  EXPECT_EQ(hid[0].spec, "hid:" + (roots.dev / "hidraw0").string());
  EXPECT_EQ(detail::serial_from_by_id("usb-Arduino__www.arduino.cc__0043_85736323838351F0E1C2-if00"),
            "85736323838351F0E1C2");
  EXPECT_TRUE(enumerate_serial_ports({root.path / "nope", root.path / "nope"}).empty());
}

TEST(PortScan, RealSystemScansReturnCleanly) {
  // This machine has no USB bus and no hidraw devices: the scans must still return.
  (void)enumerate_serial_ports();
  auto usb = enumerate_usb_candidates(0, 0);
  if (!fs::exists("/dev/bus/usb")) {
    EXPECT_TRUE(usb.empty());
  }
  auto hid = enumerate_hidraw();
  for (const auto& h : hid) EXPECT_TRUE(h.spec.starts_with("hid:"));
}

TEST(DeviceTracker, DeduplicatesBySerial) {
  DeviceTracker t;
  EXPECT_EQ(t.attach("/dev/ttyACM0", "SN1"), DeviceTracker::Verdict::kNew);
  EXPECT_EQ(t.attach("/dev/ttyACM0", "SN1"),
            DeviceTracker::Verdict::kDuplicate);  // duplicate arrival
  EXPECT_EQ(t.attach("/dev/ttyACM1", "SN1"),
            DeviceTracker::Verdict::kDuplicate);  // same serial elsewhere
  EXPECT_EQ(t.attached(), 1U);
  EXPECT_FALSE(t.detach("/dev/ttyACM1"));  // the duplicate leaving changes nothing
  EXPECT_FALSE(t.detach("/dev/ttyXYZ"));   // departure without arrival
  EXPECT_EQ(t.detach("/dev/ttyACM0").value_or(""), "SN1");
  EXPECT_FALSE(t.detach("/dev/ttyACM0"));  // second departure
  EXPECT_EQ(t.attach("/dev/ttyACM3", "SN1"), DeviceTracker::Verdict::kReconnected);
  EXPECT_EQ(t.location_of("SN1").value_or(""), "/dev/ttyACM3");
}

std::vector<DeviceEvent> wait_events(DeviceDiscovery& d, std::size_t want, int timeout_ms) {
  std::vector<DeviceEvent> out;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  while (out.size() < want && std::chrono::steady_clock::now() < deadline) {
    pollfd pfd{d.fd(), POLLIN, 0};
    ::poll(&pfd, 1, 50);
    for (auto& e : d.drain()) out.push_back(std::move(e));
  }
  return out;
}

TEST(Hotplug, MonitorReportsExistingThenChanges) {
  testing::TempDir dir;
  testing::Pty a;
  fs::create_symlink(a.slave_path, dir.path / "imu0");  // exists before the monitor starts
  HotplugOptions opt;
  opt.dirs = {{dir.path, "imu", false, ""}};
  opt.rescan_interval_ms = 100;
  auto mon = HotplugMonitor::create(opt);
  ASSERT_TRUE(mon);
  auto first = (*mon)->drain();
  ASSERT_EQ(first.size(), 1U);
  EXPECT_EQ(first[0].kind, LocationEventKind::kArrived);
  EXPECT_EQ(first[0].port.location, fs::canonical(a.slave_path).string());
  EXPECT_EQ((*mon)->usb_mode(), "off");
  fs::create_symlink(a.slave_path, dir.path / "imu-alias");       // same node: no event
  fs::create_symlink("/nonexistent", dir.path / "imu-dangling");  // not a node: no event
  fs::remove(dir.path / "imu0");
  std::vector<LocationEvent> evs;
  for (int i = 0; i < 10; ++i) {
    pollfd pfd{(*mon)->fd(), POLLIN, 0};
    ::poll(&pfd, 1, 100);
    for (auto& e : (*mon)->drain()) evs.push_back(e);
  }
  EXPECT_TRUE(evs.empty()) << "alias still present, so no departure";
  fs::remove(dir.path / "imu-alias");
  for (int i = 0; i < 20 && evs.empty(); ++i) {
    pollfd pfd{(*mon)->fd(), POLLIN, 0};
    ::poll(&pfd, 1, 100);
    for (auto& e : (*mon)->drain()) evs.push_back(e);
  }
  ASSERT_EQ(evs.size(), 1U);
  EXPECT_EQ(evs[0].kind, LocationEventKind::kDeparted);
}

TEST(Hotplug, DirectoryCreatedLaterOrRecreatedIsWatched) {
  testing::TempDir root;
  const fs::path by_id = root.path / "by-id";  // does not exist yet, like /dev/serial/by-id
  testing::Pty a;
  HotplugOptions opt;
  opt.dirs = {{by_id, "", false, ""}};
  opt.rescan_interval_ms = 100;
  auto mon = HotplugMonitor::create(opt);
  ASSERT_TRUE(mon);
  EXPECT_TRUE((*mon)->drain().empty());
  auto wait_one = [&] {
    std::vector<LocationEvent> evs;
    for (int i = 0; i < 40 && evs.empty(); ++i) {
      pollfd pfd{(*mon)->fd(), POLLIN, 0};
      ::poll(&pfd, 1, 50);
      for (auto& e : (*mon)->drain()) evs.push_back(e);
    }
    return evs;
  };
  for (int round = 0; round < 2; ++round) {
    fs::create_directory(by_id);
    fs::create_symlink(a.slave_path, by_id / "usb-calibd_IMU_SN9-if00");
    auto arrived = wait_one();
    ASSERT_EQ(arrived.size(), 1U) << "round " << round;
    EXPECT_EQ(arrived[0].kind, LocationEventKind::kArrived);
    EXPECT_EQ(arrived[0].port.serial_hint, "SN9");
    fs::remove_all(by_id);
    auto departed = wait_one();
    ASSERT_EQ(departed.size(), 1U) << "round " << round;
    EXPECT_EQ(departed[0].kind, LocationEventKind::kDeparted);
  }
}

TEST(Hotplug, AppearDisappearAndSerialDeduplication) {
  testing::TempDir dir;
  // Ptys first, discovery last: it is destroyed before them, so it can never probe a pty
  // number that another process (a parallel test) reuses after ours are freed.
  testing::Pty pty1;
  testing::Pty pty2;
  testing::FakeWirePeer peer1(::dup(pty1.master), {});
  testing::FakeWirePeer peer2(::dup(pty2.master), {});  // same serial FAKE-0001
  HotplugOptions opt;
  opt.dirs = {{dir.path, "imu", false, ""}};
  opt.rescan_interval_ms = 200;
  auto disc = DeviceDiscovery::create(opt, {{"probe_ms", "100"}});
  ASSERT_TRUE(disc);
  EXPECT_TRUE(wait_events(**disc, 1, 200).empty());
  fs::create_symlink(pty1.slave_path, dir.path / "imu0");
  auto ev = wait_events(**disc, 1, 5000);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, DeviceEventKind::kAttached);
  EXPECT_EQ(ev[0].serial, "FAKE-0001");
  EXPECT_FALSE(ev[0].reconnected);
  ASSERT_NE(ev[0].device, nullptr);
  std::shared_ptr<Device> held = ev[0].device;  // the daemon keeps it; dropping it detaches
  ev.clear();

  fs::create_symlink(pty2.slave_path, dir.path / "imu1");  // another port, same serial
  EXPECT_TRUE(wait_events(**disc, 1, 1000).empty());

  fs::remove(dir.path / "imu0");
  ev = wait_events(**disc, 1, 5000);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, DeviceEventKind::kDetached);
  EXPECT_EQ(ev[0].serial, "FAKE-0001");
  ev.clear();
  held.reset();

  fs::create_symlink(pty1.slave_path, dir.path / "imu0");  // re-arrival
  ev = wait_events(**disc, 1, 5000);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, DeviceEventKind::kAttached);
  EXPECT_TRUE(ev[0].reconnected);
  disc->reset();
}

TEST(Hotplug, SilentPortIsReportedUnidentifiedNotOpened) {
  testing::TempDir dir;
  testing::Pty silent;  // nobody answers on the master
  HotplugOptions opt;
  opt.dirs = {{dir.path, "imu", false, ""}};
  opt.rescan_interval_ms = 200;
  auto disc = DeviceDiscovery::create(opt, {{"probe_ms", "30"}});
  ASSERT_TRUE(disc);
  fs::create_symlink(silent.slave_path, dir.path / "imu9");
  auto ev = wait_events(**disc, 1, 5000);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, DeviceEventKind::kUnidentified);
  EXPECT_EQ(ev[0].device, nullptr);
  EXPECT_NE(ev[0].error.find("text-stream: no match"), std::string::npos) << ev[0].error;
  EXPECT_NE(ev[0].error.find("calibd-wire: no match"), std::string::npos) << ev[0].error;
}

TEST(Hotplug, NamedFamilyOpensWithoutTheProbeChain) {
  testing::TempDir dir;
  testing::Pty silent;
  HotplugOptions opt;
  opt.dirs = {{dir.path, "imu", false, ""}};
  opt.rescan_interval_ms = 200;
  auto disc = DeviceDiscovery::create(opt, {{"family", "calibd-wire"}, {"probe_ms", "30"}});
  ASSERT_TRUE(disc);
  fs::create_symlink(silent.slave_path, dir.path / "imu9");
  auto ev = wait_events(**disc, 1, 5000);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, DeviceEventKind::kProbeFailed);  // its own GET_INFO probe timed out
  EXPECT_EQ(ev[0].family, "calibd-wire");
  EXPECT_NE(ev[0].error.find("GET_INFO"), std::string::npos) << ev[0].error;
}

}  // namespace
}  // namespace calib::drivers
