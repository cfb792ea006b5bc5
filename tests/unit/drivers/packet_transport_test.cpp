// SPDX-License-Identifier: MIT
// USB and HID paths through their framing layer with in-memory links (this machine has no
// USB bus and no hidraw devices): PacketTransport buffering and gone reporting, HID report
// packing/unpacking and malformed reports, calibd-wire over HID end to end, libusb error
// mapping, and enumeration returning cleanly when no device exists.
#include <gtest/gtest.h>
#include <libusb-1.0/libusb.h>
#include <sys/stat.h>

#include <condition_variable>
#include <deque>
#include <mutex>
#include <thread>

#include "calib/drivers/hid_transport.hpp"
#include "calib/drivers/usb_transport.hpp"
#include "calib/drivers/wire_device.hpp"
#include "calib/proto/hid_report.hpp"
#include "test_util.hpp"

namespace calib::drivers {
namespace {

// In-memory HID device: the test pushes input reports, reads output reports; `unplug()`
// makes the next read fail as hid_read does.
struct MemoryHid {
  std::mutex mutex;
  std::condition_variable cv;
  std::deque<std::vector<std::uint8_t>> input;
  std::vector<proto::HidReport> output;
  bool unplugged = false;

  void push(std::vector<std::uint8_t> report) {
    std::lock_guard lock(mutex);
    input.push_back(std::move(report));
    cv.notify_all();
  }
  void unplug() {
    std::lock_guard lock(mutex);
    unplugged = true;
    cv.notify_all();
  }
};

class MemoryHidIo final : public HidReportIo {
 public:
  explicit MemoryHidIo(std::shared_ptr<MemoryHid> hid) : hid_(std::move(hid)) {}
  Result<void> open() override { return {}; }
  void close() noexcept override {}
  Result<std::size_t> read_report(std::span<std::uint8_t> out, int timeout_ms) override {
    std::unique_lock lock(hid_->mutex);
    hid_->cv.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                      [&] { return !hid_->input.empty() || hid_->unplugged; });
    if (!hid_->input.empty()) {
      auto r = std::move(hid_->input.front());
      hid_->input.pop_front();
      const std::size_t n = std::min(r.size(), out.size());
      std::copy_n(r.begin(), n, out.begin());
      return n;
    }
    if (hid_->unplugged) return fail(ErrorCode::kDeviceGone, "memory hid: unplugged");
    return std::size_t{0};
  }
  Result<void> write_report(const proto::HidReport& report) override {
    std::lock_guard lock(hid_->mutex);
    if (hid_->unplugged) return fail(ErrorCode::kDeviceGone, "memory hid: unplugged");
    hid_->output.push_back(report);
    return {};
  }
  std::string description() const override { return "hid:memory"; }

 private:
  std::shared_ptr<MemoryHid> hid_;
};

std::vector<std::uint8_t> report_with(std::initializer_list<std::uint8_t> data) {
  std::vector<std::uint8_t> r(proto::kHidReportSize, 0);
  r[0] = proto::kHidReportId;
  r[1] = static_cast<std::uint8_t>(data.size());
  std::copy(data.begin(), data.end(), r.begin() + 2);
  return r;
}

std::vector<std::uint8_t> read_all(Transport& t, std::size_t want) {
  std::vector<std::uint8_t> got;
  std::array<std::uint8_t, 512> buf{};
  for (int i = 0; i < 100 && got.size() < want; ++i) {
    auto ready = wait_readable(t, -1, 50);
    if (!ready) break;
    auto n = t.read(buf);
    if (!n) break;
    got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(*n));
  }
  return got;
}

TEST(HidTransport, UnpacksReportsIntoByteStream) {
  auto hid = std::make_shared<MemoryHid>();
  auto t = make_packet_transport(make_hid_link(std::make_unique<MemoryHidIo>(hid)));
  ASSERT_TRUE(t->open());
  hid->push(report_with({1, 2, 3}));
  hid->push(report_with({4, 5}));
  EXPECT_EQ(read_all(*t, 5), (std::vector<std::uint8_t>{1, 2, 3, 4, 5}));
  t->close();
}

TEST(HidTransport, MalformedReportBecomesDelimiter) {
  auto hid = std::make_shared<MemoryHid>();
  auto t = make_packet_transport(make_hid_link(std::make_unique<MemoryHidIo>(hid)));
  ASSERT_TRUE(t->open());
  auto bad_id = report_with({9, 9});
  bad_id[0] = 0x02;
  auto dirty = report_with({7});
  dirty[40] = 0xEE;  // non-zero padding
  hid->push(bad_id);
  hid->push(dirty);
  hid->push(std::vector<std::uint8_t>(10, 1));  // short report
  hid->push(report_with({8}));
  EXPECT_EQ(read_all(*t, 4), (std::vector<std::uint8_t>{0, 0, 0, 8}));
}

TEST(HidTransport, WritesArePackedIntoReports) {
  auto hid = std::make_shared<MemoryHid>();
  auto t = make_packet_transport(make_hid_link(std::make_unique<MemoryHidIo>(hid)));
  ASSERT_TRUE(t->open());
  std::vector<std::uint8_t> stream(150);
  for (std::size_t i = 0; i < stream.size(); ++i) stream[i] = static_cast<std::uint8_t>(i + 1);
  ASSERT_TRUE(t->write(stream, 100));
  std::lock_guard lock(hid->mutex);
  ASSERT_EQ(hid->output.size(), 3U);  // 62 + 62 + 26
  std::vector<std::uint8_t> back;
  for (const auto& r : hid->output) {
    auto data = proto::hid_unpack_report(r);
    ASSERT_TRUE(data);
    back.insert(back.end(), data->begin(), data->end());
  }
  EXPECT_EQ(back, stream);
}

TEST(HidTransport, UnplugDeliversBufferedBytesThenGone) {
  auto hid = std::make_shared<MemoryHid>();
  auto t = make_packet_transport(make_hid_link(std::make_unique<MemoryHidIo>(hid)));
  ASSERT_TRUE(t->open());
  hid->push(report_with({42}));
  hid->unplug();
  std::array<std::uint8_t, 16> buf{};
  Result<std::size_t> r = std::size_t{0};
  std::vector<std::uint8_t> got;
  for (int i = 0; i < 100 && r; ++i) {
    ASSERT_TRUE(wait_readable(*t, -1, 50));
    r = t->read(buf);
    if (r) got.insert(got.end(), buf.begin(), buf.begin() + static_cast<long>(*r));
  }
  EXPECT_EQ(got, std::vector<std::uint8_t>{42});
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone);
  EXPECT_EQ(t->write(buf, 10).error().code, ErrorCode::kDeviceGone);
}

// A HID "device" that answers GET_INFO, proving the wire device runs unchanged over HID
// reports, including frames that span reports.
TEST(HidTransport, WireDeviceProbesOverHidReports) {
  auto hid = std::make_shared<MemoryHid>();
  std::atomic<bool> stop{false};
  std::thread device([&] {
    proto::FrameDecoder decoder;
    std::size_t seen = 0;
    while (!stop) {
      std::vector<proto::HidReport> out;
      {
        std::unique_lock lock(hid->mutex);
        hid->cv.wait_for(lock, std::chrono::milliseconds(5));
        for (; seen < hid->output.size(); ++seen) out.push_back(hid->output[seen]);
      }
      for (const auto& r : out) {
        (void)proto::hid_feed_report(r, decoder, [&](const proto::FrameView& f) {
          if (f.header.type != proto::MsgType::kGetInfo) return;
          proto::DeviceInfo info;
          info.vendor = "calibd";
          info.model = "hid-imu";
          info.serial = "HID-7";
          info.firmware = "1";
          info.counts_per_g = 1000.0F;
          proto::PayloadBuffer p{};
          const std::size_t n = proto::encode_info(info, p);
          proto::EncodedFrame frame{};
          auto len = proto::encode_frame(proto::MsgType::kInfo, f.header.seq, std::span(p.data(), n), frame);
          for (const auto& rep : proto::hid_pack_stream(std::span(frame.data(), *len))) {
            hid->push(std::vector<std::uint8_t>(rep.begin(), rep.end()));
          }
        });
      }
    }
  });
  auto dev = open_wire_device(make_packet_transport(make_hid_link(std::make_unique<MemoryHidIo>(hid))));
  stop = true;
  device.join();
  ASSERT_TRUE(dev) << dev.error().message;
  EXPECT_EQ((*dev)->identity().serial, "HID-7");
  EXPECT_EQ((*dev)->identity().model, "hid-imu");
}

// Bulk links carry the stream unchanged; this exercises PacketTransport with a scripted link.
class ScriptedLink final : public PacketLink {
 public:
  std::deque<Result<std::size_t>> script;  // results of successive receive() calls
  std::vector<std::uint8_t> fill{0xAB};
  bool opened = false;
  Result<void> open() override {
    opened = true;
    return {};
  }
  void close() noexcept override { opened = false; }
  Result<std::size_t> receive(std::span<std::uint8_t> out, int timeout_ms) override {
    if (script.empty()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(timeout_ms));
      return std::size_t{0};
    }
    auto r = script.front();
    script.pop_front();
    if (r) std::fill_n(out.begin(), *r, fill[0]);
    return r;
  }
  Result<void> send(std::span<const std::uint8_t>, int) override { return {}; }
  std::string description() const override { return "usb:scripted"; }
};

TEST(UsbTransport, LibusbNoDeviceMapsToGone) {
  EXPECT_EQ(usb_error(LIBUSB_ERROR_NO_DEVICE, "x").code, ErrorCode::kDeviceGone);
  EXPECT_EQ(usb_error(LIBUSB_ERROR_ACCESS, "x").code, ErrorCode::kPermission);
  EXPECT_EQ(usb_error(LIBUSB_ERROR_BUSY, "x").code, ErrorCode::kBusy);
  EXPECT_EQ(usb_error(LIBUSB_ERROR_TIMEOUT, "x").code, ErrorCode::kTimeout);
  EXPECT_NE(usb_error(LIBUSB_ERROR_NO_DEVICE, "bulk").message.find("LIBUSB_ERROR_NO_DEVICE"), std::string::npos);
}

TEST(UsbTransport, PacketTransportDeliversThenReportsGone) {
  auto link = std::make_unique<ScriptedLink>();
  link->script = {std::size_t{100}, std::size_t{0}, std::size_t{28},
                  fail(ErrorCode::kDeviceGone, "LIBUSB_ERROR_NO_DEVICE")};
  auto t = make_packet_transport(std::move(link));
  ASSERT_TRUE(t->open());
  auto got = read_all(*t, 128);
  EXPECT_EQ(got.size(), 128U);
  std::array<std::uint8_t, 8> buf{};
  ASSERT_TRUE(wait_readable(*t, -1, 1000));
  auto r = t->read(buf);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone);
}

TEST(UsbTransport, BoundedBufferDropsAndDelimits) {
  auto link = std::make_unique<ScriptedLink>();
  link->script = {std::size_t{60}, std::size_t{60}, std::size_t{10}};
  auto t = make_packet_transport(std::move(link), 100);  // tiny buffer, consumer absent
  ASSERT_TRUE(t->open());
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  auto got = read_all(*t, 71);
  ASSERT_EQ(got.size(), 71U);  // 60 kept, second chunk dropped for a 0x00, 10 kept
  EXPECT_EQ(got[60], 0x00);
}

TEST(UsbTransport, OpenCloseCyclesLeakNoFd) {
  const int before = testing::count_open_fds();
  for (int i = 0; i < 1000; ++i) {
    auto t = make_packet_transport(std::make_unique<ScriptedLink>());
    ASSERT_TRUE(t->open());
    t->close();
  }
  EXPECT_EQ(testing::count_open_fds(), before);
}

TEST(UsbTransport, EnumerationReturnsCleanly) {
  auto list = enumerate_usb();
  if (!list) {
    EXPECT_EQ(list.error().code, ErrorCode::kUnsupported) << list.error().message;
    return;
  }
  struct stat st {};
  if (::stat("/dev/bus/usb", &st) != 0) {
    EXPECT_TRUE(list->empty());
  }
  UsbBulkOptions opt;
  opt.vendor_id = 0x1209;
  opt.product_id = 0xCA1B;
  auto t = make_usb_transport(opt);
  auto r = t->open();
  if (list->empty()) {
    ASSERT_FALSE(r);
    EXPECT_EQ(r.error().code, ErrorCode::kNotFound) << r.error().message;
  }
}

TEST(HidTransport, EnumerationReturnsCleanlyAndMissingNodeIsNotFound) {
  auto list = enumerate_hid();
  ASSERT_TRUE(list) << list.error().message;
  bool any_hidraw = false;
  for (int i = 0; i < 16; ++i) {
    struct stat st {};
    any_hidraw = any_hidraw || ::stat(("/dev/hidraw" + std::to_string(i)).c_str(), &st) == 0;
  }
  if (!any_hidraw) {
    EXPECT_TRUE(list->empty());
  }
  auto t = make_hid_transport("/dev/hidraw-does-not-exist");
  auto r = t->open();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNotFound);
}

}  // namespace
}  // namespace calib::drivers
