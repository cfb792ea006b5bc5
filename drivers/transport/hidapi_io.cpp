// SPDX-License-Identifier: MIT
// hidapi (hidraw backend) report I/O and enumeration. Problem: hidapi reports failure only
// as -1 plus a wide-string message; on hidraw a read of -1 after the device node vanished
// is the unplug signal. Survives: no hidraw devices (empty enumeration), open failures
// (kNotFound/kPermission as the node says), unplug mid-read (kDeviceGone), hid_init called
// from several threads (std::call_once).
#include <hidapi/hidapi.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <mutex>

#include "calib/drivers/hid_transport.hpp"

namespace calib::drivers {
namespace {

Result<void> ensure_hid_init() {
  static std::once_flag once;
  static int status = 0;
  std::call_once(once, [] { status = hid_init(); });
  if (status != 0) return fail(ErrorCode::kIo, "hid_init failed");
  return {};
}

std::string narrow(const wchar_t* w) {
  std::string s;
  if (w == nullptr) return s;
  for (; *w != 0; ++w) s.push_back(*w < 0x80 ? static_cast<char>(*w) : '?');
  return s;
}

class HidapiReportIo final : public HidReportIo {
 public:
  explicit HidapiReportIo(std::string path) : path_(std::move(path)) {}
  ~HidapiReportIo() override { close(); }

  Result<void> open() override {
    if (dev_ != nullptr) return {};
    if (auto r = ensure_hid_init(); !r) return r;
    if (::access(path_.c_str(), F_OK) != 0) return fail(ErrorCode::kNotFound, description() + ": no such device");
    if (::access(path_.c_str(), R_OK | W_OK) != 0) return fail(ErrorCode::kPermission, description() + ": no access");
    dev_ = hid_open_path(path_.c_str());
    if (dev_ == nullptr) return fail(ErrorCode::kIo, description() + ": hid_open_path: " + narrow(hid_error(nullptr)));
    return {};
  }

  void close() noexcept override {
    if (dev_ != nullptr) hid_close(dev_);
    dev_ = nullptr;
  }

  Result<std::size_t> read_report(std::span<std::uint8_t> out, int timeout_ms) override {
    if (dev_ == nullptr) return fail(ErrorCode::kState, description() + ": not open");
    const int n = hid_read_timeout(dev_, out.data(), out.size(), timeout_ms);
    if (n < 0) return fail(ErrorCode::kDeviceGone, description() + ": hid_read: " + narrow(hid_error(dev_)));
    return static_cast<std::size_t>(n);
  }

  Result<void> write_report(const proto::HidReport& report) override {
    if (dev_ == nullptr) return fail(ErrorCode::kState, description() + ": not open");
    const int n = hid_write(dev_, report.data(), report.size());
    if (n < 0) {
      const ErrorCode code = ::access(path_.c_str(), F_OK) != 0 ? ErrorCode::kDeviceGone : ErrorCode::kIo;
      return fail(code, description() + ": hid_write: " + narrow(hid_error(dev_)));
    }
    return {};
  }

  std::string description() const override { return "hid:" + path_; }

 private:
  std::string path_;
  hid_device* dev_ = nullptr;
};

}  // namespace

std::unique_ptr<HidReportIo> make_hidapi_report_io(std::string path) {
  return std::make_unique<HidapiReportIo>(std::move(path));
}

Result<std::vector<HidDeviceInfo>> enumerate_hid(std::uint16_t vendor_id, std::uint16_t product_id) {
  if (auto r = ensure_hid_init(); !r) return std::unexpected(r.error());
  std::vector<HidDeviceInfo> out;
  hid_device_info* list = hid_enumerate(vendor_id, product_id);
  for (hid_device_info* d = list; d != nullptr; d = d->next) {
    out.push_back({d->path != nullptr ? d->path : "", d->vendor_id, d->product_id, narrow(d->serial_number),
                   narrow(d->product_string)});
  }
  hid_free_enumeration(list);
  return out;
}

}  // namespace calib::drivers
