// SPDX-License-Identifier: MIT
// calibd-wire device against the real mock_device binary over ptys: probe identity (the
// serial from INFO, not the tty name), streaming with contiguous sequence numbers, the
// calibration write sequence (success, and the NAK path with --nak-writes), device gone when
// the mock is killed, and hotplug discovery of the mock's pty link appearing and vanishing.
#include <gtest/gtest.h>
#include <poll.h>

#include <array>
#include <chrono>
#include <thread>
#include <vector>

#include "calib/drivers/discovery.hpp"
#include "calib/drivers/registry.hpp"
#include "calib/drivers/wire_device.hpp"
#include "calibd_wire/record_mapping.hpp"
#include "mock_process.hpp"

namespace calib::drivers {
namespace {

using testing::MockProcess;

Calibration make_calibration() {
  cal_record r{};
  r.model_id = CAL_MODEL_M9;
  const float k = 9.80665F / 2048.0F;
  const float m[9] = {k, 0, 0, 1e-6F, k, 0, -2e-6F, 3e-6F, k};
  for (int i = 0; i < 9; ++i) r.matrix[i] = m[i];
  r.bias[0] = 10.0F;
  r.bias[1] = -20.0F;
  r.bias[2] = 5.5F;
  r.ref_temp_c = 25.0F;
  r.g_mps2 = 9.80665F;
  r.calibrated_unix_s = 1'800'000'000ULL;
  return wire::calibration_from_record(r);
}

Result<std::unique_ptr<Device>> open_mock(const MockProcess& mock, int index = -1) {
  return open_device(*parse_device_spec(mock.pty(index)));
}

TEST(WireVsMock, ProbeIdentityFromInfo) {
  MockProcess mock({"--rate", "1000"});
  ASSERT_TRUE(mock.ready());
  auto dev = open_mock(mock);
  ASSERT_TRUE(dev) << dev.error().message;
  const Identity& id = (*dev)->identity();
  EXPECT_EQ(id.family, "calibd-wire");
  EXPECT_FALSE(id.serial.empty());
  EXPECT_EQ(id.serial.find("/"), std::string::npos) << "serial must not be a path: " << id.serial;
  EXPECT_EQ(id.serial.find("imu"), std::string::npos);
  EXPECT_GT((*dev)->capabilities().counts_per_g, 0.0);
  EXPECT_FALSE((*dev)->capabilities().rates_hz.empty());
}

TEST(WireVsMock, StreamsContiguousSequence) {
  MockProcess mock({"--rate", "2000"});
  ASSERT_TRUE(mock.ready());
  auto dev = open_mock(mock);
  ASSERT_TRUE(dev) << dev.error().message;
  SampleRing ring(8192);
  ASSERT_TRUE((*dev)->start_stream(ring));
  std::vector<Sample> got;
  std::array<Sample, 256> buf{};
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
  while (got.size() < 2000 && std::chrono::steady_clock::now() < deadline) {
    const std::size_t n = ring.pop_bulk(buf);
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(n));
    if (n == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  ASSERT_TRUE((*dev)->stop_stream());
  ASSERT_GE(got.size(), 2000U);
  const StreamStats s = (*dev)->stats();
  for (std::size_t i = 1; i < got.size(); ++i) {
    ASSERT_EQ(got[i].seq, got[i - 1].seq + 1)
        << "at " << i << "; driver gaps " << s.sequence_gaps << " rejected " << s.frames_rejected << " discarded "
        << s.bytes_discarded << "; mock stats: " << mock.stats_text();
    ASSERT_GT(got[i].t_us, got[i - 1].t_us);
  }
  EXPECT_EQ(s.sequence_gaps, 0U);
  EXPECT_EQ(s.ring_overruns, 0U);
  EXPECT_EQ(s.frames_rejected, 0U);
}

TEST(WireVsMock, WriteCalibrationRoundTrip) {
  MockProcess mock({});
  ASSERT_TRUE(mock.ready());
  auto dev = open_mock(mock);
  ASSERT_TRUE(dev) << dev.error().message;
  ASSERT_TRUE((*dev)->capabilities().flash_calibration);
  auto before = (*dev)->read_calibration();
  ASSERT_TRUE(before) << before.error().message;
  auto r = (*dev)->write_calibration(make_calibration(), before->generation + 1);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_TRUE(r->has_calibration);
  EXPECT_EQ(r->generation, before->generation + 1);
  auto after = (*dev)->read_calibration();
  ASSERT_TRUE(after);
  EXPECT_EQ(after->generation, r->generation);
  EXPECT_DOUBLE_EQ(after->value.bias[1], -20.0);
  EXPECT_EQ(after->value, make_calibration());
  Calibration second = make_calibration();
  second.bias[0] = 11.0;
  auto r2 = (*dev)->write_calibration(second, r->generation + 1);
  ASSERT_TRUE(r2) << r2.error().message;
  EXPECT_EQ(r2->generation, r->generation + 1);
}

TEST(WireVsMock, NakWritesKeepOldRecord) {
  MockProcess mock({"--nak-writes"});
  ASSERT_TRUE(mock.ready());
  auto dev = open_mock(mock);
  ASSERT_TRUE(dev) << dev.error().message;
  auto before = (*dev)->read_calibration();
  ASSERT_TRUE(before);
  auto r = (*dev)->write_calibration(make_calibration(), before->generation + 1);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNak) << r.error().message;
  EXPECT_EQ(r.error().message.rfind("stage: ", 0), 0U) << r.error().message;
  auto after = (*dev)->read_calibration();
  ASSERT_TRUE(after);
  EXPECT_EQ(after->generation, before->generation);
  EXPECT_EQ(after->has_calibration, before->has_calibration);
}

TEST(WireVsMock, KilledMockIsDeviceGone) {
  MockProcess mock({"--rate", "1000"});
  ASSERT_TRUE(mock.ready());
  auto dev = open_mock(mock);
  ASSERT_TRUE(dev) << dev.error().message;
  SampleRing ring(8192);
  ASSERT_TRUE((*dev)->start_stream(ring));
  mock.kill(SIGKILL);
  for (int i = 0; i < 400 && !(*dev)->gone(); ++i) std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_TRUE((*dev)->gone());
  auto r = (*dev)->read_calibration();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone);
}

TEST(WireVsMock, InjectedFaultsAreCountedNotFatal) {
  MockProcess mock({"--rate", "4000", "--corrupt-rate", "0.0005", "--garbage-rate", "0.02", "--drop-rate", "0.02"});
  ASSERT_TRUE(mock.ready());
  auto dev = open_mock(mock);  // probe retries through the faults
  ASSERT_TRUE(dev) << dev.error().message;
  SampleRing ring(16384);
  ASSERT_TRUE((*dev)->start_stream(ring));
  std::array<Sample, 256> buf{};
  std::uint64_t consumed = 0;
  const auto end = std::chrono::steady_clock::now() + std::chrono::milliseconds(1500);
  while (std::chrono::steady_clock::now() < end) {
    const std::size_t n = ring.pop_bulk(buf);
    consumed += n;
    if (n == 0) std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  auto stop = (*dev)->stop_stream();
  EXPECT_TRUE(stop) << stop.error().message;
  const StreamStats s = (*dev)->stats();
  EXPECT_FALSE((*dev)->gone());
  EXPECT_GT(consumed, 1000U);
  EXPECT_GT(s.sequence_gaps, 0U) << "dropped frames must show up as sequence gaps";
  EXPECT_GT(s.frames_rejected + s.bytes_discarded, 0U) << "garbage and bit flips must be rejected";
  EXPECT_EQ(s.ring_overruns, 0U);
}

TEST(WireVsMock, FixtureDevicesHaveDistinctSerials) {
  MockProcess mock({"--fixture", "3"});
  ASSERT_TRUE(mock.ready());
  std::vector<std::string> serials;
  for (int i = 0; i < 3; ++i) {
    auto dev = open_mock(mock, i);
    ASSERT_TRUE(dev) << dev.error().message;
    serials.push_back((*dev)->identity().serial);
  }
  EXPECT_NE(serials[0], serials[1]);
  EXPECT_NE(serials[1], serials[2]);
}

TEST(WireVsMock, HotplugSeesMockAppearAndVanish) {
  std::filesystem::path watch;
  {
    std::string tmpl = (std::filesystem::temp_directory_path() / "calib-sim-hp-XXXXXX").string();
    watch = ::mkdtemp(tmpl.data());
  }
  HotplugOptions opt;
  opt.dirs = {{watch, "imu", false, ""}};
  opt.rescan_interval_ms = 200;
  auto disc = DeviceDiscovery::create(opt);
  ASSERT_TRUE(disc);
  auto wait = [&](std::size_t want) {
    std::vector<DeviceEvent> out;
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(8);
    while (out.size() < want && std::chrono::steady_clock::now() < deadline) {
      pollfd pfd{(*disc)->fd(), POLLIN, 0};
      ::poll(&pfd, 1, 50);
      for (auto& e : (*disc)->drain()) out.push_back(std::move(e));
    }
    return out;
  };
  auto m = std::make_unique<MockProcess>(std::vector<std::string>{});
  MockProcess* mock = m.get();
  ASSERT_TRUE(mock->ready());
  std::filesystem::create_symlink(std::filesystem::read_symlink(mock->pty()), watch / "imu0");
  auto ev = wait(1);
  ASSERT_EQ(ev.size(), 1U);
  ASSERT_EQ(ev[0].kind, DeviceEventKind::kAttached) << ev[0].error;
  std::shared_ptr<Device> held = ev[0].device;
  const std::string serial = ev[0].serial;
  // The link goes first (as udev removes by-id links), then the mock dies: discovery must
  // never re-probe a freed pty number that a parallel test may already have reused.
  std::filesystem::remove(watch / "imu0");
  m.reset();
  ev = wait(1);
  ASSERT_EQ(ev.size(), 1U);
  EXPECT_EQ(ev[0].kind, DeviceEventKind::kDetached);
  EXPECT_EQ(ev[0].serial, serial);
  held.reset();
  disc->reset();
  std::error_code ec;
  std::filesystem::remove_all(watch, ec);
}

}  // namespace
}  // namespace calib::drivers
