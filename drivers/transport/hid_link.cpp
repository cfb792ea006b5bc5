// SPDX-License-Identifier: MIT
// HID report framing as a PacketLink (see hid_transport.hpp). Problem: HID moves fixed
// 64-byte reports, the wire protocol is a byte stream. Outbound bytes are packed into as
// many reports as needed (hid_pack_report); inbound reports are validated and unpacked
// (hid_unpack_report). Survives: malformed reports (wrong id, bad length, dirty padding:
// dropped, counted, replaced by a 0x00 delimiter), timeouts (0 bytes), the device vanishing
// (kDeviceGone from the report I/O is passed up).
#include <algorithm>
#include <array>

#include "calib/drivers/hid_transport.hpp"

namespace calib::drivers {
namespace {

class HidLink final : public PacketLink {
 public:
  explicit HidLink(std::unique_ptr<HidReportIo> io) : io_(std::move(io)) {}
  ~HidLink() override { close(); }

  Result<void> open() override { return io_->open(); }
  void close() noexcept override { io_->close(); }

  Result<std::size_t> receive(std::span<std::uint8_t> out, int timeout_ms) override {
    if (out.size() < proto::kHidMaxData) return fail(ErrorCode::kInvalidArgument, "hid: buffer too small");
    std::array<std::uint8_t, proto::kHidReportSize + 1> report{};
    auto n = io_->read_report(report, timeout_ms);
    if (!n) return std::unexpected(n.error());
    if (*n == 0) return std::size_t{0};
    auto data = proto::hid_unpack_report(std::span<const std::uint8_t>(report.data(), *n));
    if (!data) {
      out[0] = 0;  // delimiter: the decoder rejects the frame this report belonged to
      return std::size_t{1};
    }
    std::copy(data->begin(), data->end(), out.begin());
    return data->size();
  }

  Result<void> send(std::span<const std::uint8_t> bytes, int) override {
    while (!bytes.empty()) {
      proto::HidReport report{};
      const std::size_t took = proto::hid_pack_report(bytes, report);
      if (auto r = io_->write_report(report); !r) return r;
      bytes = bytes.subspan(took);
    }
    return {};
  }

  std::string description() const override { return io_->description(); }

 private:
  std::unique_ptr<HidReportIo> io_;
};

}  // namespace

std::unique_ptr<PacketLink> make_hid_link(std::unique_ptr<HidReportIo> io) {
  return std::make_unique<HidLink>(std::move(io));
}

std::unique_ptr<Transport> make_hid_transport(std::string path) {
  return make_packet_transport(make_hid_link(make_hidapi_report_io(std::move(path))));
}

}  // namespace calib::drivers
