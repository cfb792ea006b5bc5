// SPDX-License-Identifier: MIT
// libusb-1.0 bulk link (see usb_transport.hpp). Problem: bulk IN data only arrives while
// the host has a transfer pending, and libusb reports completion through callbacks run
// from libusb_handle_events on whatever thread calls it. Here receive() (the pump thread)
// is that thread: it handles events and hands completed data up; callbacks resubmit at
// once. Survives: unplug (LIBUSB_ERROR_NO_DEVICE / TRANSFER_NO_DEVICE → kDeviceGone), a
// stalled or failed transfer (reported gone rather than retried forever), a kernel driver
// bound to the interface (detached only when asked, re-attached on close), close with
// transfers in flight (cancelled and reaped before they are freed).
#include <libusb-1.0/libusb.h>

#include <algorithm>
#include <cstdio>
#include <cstring>
#include <deque>
#include <optional>
#include <vector>

#include "calib/drivers/usb_transport.hpp"

namespace calib::drivers {

Error usb_error(int code, const std::string& what) {
  const std::string msg = what + ": " + libusb_error_name(code);
  switch (code) {
    case LIBUSB_ERROR_NO_DEVICE:
      return {ErrorCode::kDeviceGone, msg};
    case LIBUSB_ERROR_NOT_FOUND:
      return {ErrorCode::kNotFound, msg};
    case LIBUSB_ERROR_ACCESS:
      return {ErrorCode::kPermission, msg};
    case LIBUSB_ERROR_BUSY:
      return {ErrorCode::kBusy, msg};
    case LIBUSB_ERROR_TIMEOUT:
      return {ErrorCode::kTimeout, msg};
    case LIBUSB_ERROR_NOT_SUPPORTED:
      return {ErrorCode::kUnsupported, msg};
    case LIBUSB_ERROR_INVALID_PARAM:
      return {ErrorCode::kInvalidArgument, msg};
    case LIBUSB_ERROR_PIPE:
    case LIBUSB_ERROR_OVERFLOW:
      return {ErrorCode::kProtocol, msg};
    default:
      return {ErrorCode::kIo, msg};
  }
}

namespace {

std::string read_serial(libusb_device_handle* h, const libusb_device_descriptor& desc) {
  if (desc.iSerialNumber == 0) return {};
  unsigned char buf[128] = {};
  const int n = libusb_get_string_descriptor_ascii(h, desc.iSerialNumber, buf, sizeof buf);
  return n > 0 ? std::string(reinterpret_cast<char*>(buf), static_cast<std::size_t>(n)) : std::string();
}

class UsbBulkLink final : public PacketLink {
 public:
  explicit UsbBulkLink(UsbBulkOptions options) : options_(std::move(options)) {}
  ~UsbBulkLink() override { close(); }

  Result<void> open() override {
    if (handle_ != nullptr) return {};
    if (const int r = libusb_init(&ctx_); r != 0) {
      ctx_ = nullptr;
      return std::unexpected(usb_error(r, "libusb_init"));
    }
    auto found = find_and_open();
    if (!found) {
      close();
      return found;
    }
    if (options_.detach_kernel_driver && libusb_kernel_driver_active(handle_, options_.interface_number) == 1) {
      if (const int r = libusb_detach_kernel_driver(handle_, options_.interface_number); r != 0) {
        close();
        return std::unexpected(usb_error(r, description() + ": detach kernel driver"));
      }
      detached_ = true;
    }
    if (const int r = libusb_claim_interface(handle_, options_.interface_number); r != 0) {
      close();
      return std::unexpected(usb_error(r, description() + ": claim interface"));
    }
    claimed_ = true;
    gone_.reset();
    for (int i = 0; i < options_.transfers_in_flight; ++i) {
      auto slot = std::make_unique<Slot>();
      slot->link = this;
      slot->buffer.resize(static_cast<std::size_t>(options_.transfer_bytes));
      slot->transfer = libusb_alloc_transfer(0);
      if (slot->transfer == nullptr) {
        close();
        return fail(ErrorCode::kIo, description() + ": libusb_alloc_transfer");
      }
      libusb_fill_bulk_transfer(slot->transfer, handle_, options_.endpoint_in, slot->buffer.data(),
                                options_.transfer_bytes, &UsbBulkLink::on_complete, slot.get(), 0);
      if (const int r = libusb_submit_transfer(slot->transfer); r != 0) {
        libusb_free_transfer(slot->transfer);
        close();
        return std::unexpected(usb_error(r, description() + ": submit bulk IN"));
      }
      slot->in_flight = true;
      slots_.push_back(std::move(slot));
    }
    return {};
  }

  void close() noexcept override {
    for (auto& s : slots_) {
      if (s->in_flight) libusb_cancel_transfer(s->transfer);
    }
    for (int i = 0; i < 100 && any_in_flight(); ++i) {  // reap cancellations (≤ ~1 s)
      timeval tv{0, 10'000};
      libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
    }
    for (auto& s : slots_) {
      if (!s->in_flight) libusb_free_transfer(s->transfer);  // else leaked rather than freed in use
    }
    slots_.clear();
    if (handle_ != nullptr) {
      if (claimed_) libusb_release_interface(handle_, options_.interface_number);
      if (detached_) libusb_attach_kernel_driver(handle_, options_.interface_number);
      libusb_close(handle_);
    }
    claimed_ = detached_ = false;
    handle_ = nullptr;
    if (ctx_ != nullptr) libusb_exit(ctx_);
    ctx_ = nullptr;
    pending_.clear();
  }

  Result<std::size_t> receive(std::span<std::uint8_t> out, int timeout_ms) override {
    if (handle_ == nullptr) return fail(ErrorCode::kState, description() + ": not open");
    if (pending_.empty() && !gone_) {
      timeval tv{timeout_ms / 1000, static_cast<suseconds_t>(timeout_ms % 1000) * 1000};
      const int r = libusb_handle_events_timeout_completed(ctx_, &tv, nullptr);
      if (r != 0 && r != LIBUSB_ERROR_INTERRUPTED && r != LIBUSB_ERROR_TIMEOUT) {
        gone_ = usb_error(r, description() + ": handle events");
      }
    }
    if (!pending_.empty()) {
      const std::size_t n = std::min(out.size(), pending_.size());
      std::copy_n(pending_.begin(), n, out.begin());
      pending_.erase(pending_.begin(), pending_.begin() + static_cast<long>(n));
      return n;
    }
    if (gone_) return std::unexpected(Error{ErrorCode::kDeviceGone, gone_->message});
    return std::size_t{0};
  }

  Result<void> send(std::span<const std::uint8_t> bytes, int timeout_ms) override {
    if (handle_ == nullptr) return fail(ErrorCode::kState, description() + ": not open");
    std::vector<std::uint8_t> copy(bytes.begin(), bytes.end());  // libusb takes a non-const buffer
    int sent = 0;
    const int r = libusb_bulk_transfer(handle_, options_.endpoint_out, copy.data(), static_cast<int>(copy.size()),
                                       &sent, static_cast<unsigned>(timeout_ms));
    if (r != 0) return std::unexpected(usb_error(r, description() + ": bulk OUT"));
    if (static_cast<std::size_t>(sent) != copy.size()) {
      return fail(ErrorCode::kTimeout, description() + ": bulk OUT short write");
    }
    return {};
  }

  std::string description() const override {
    char buf[32];
    std::snprintf(buf, sizeof buf, "usb:%04x:%04x", options_.vendor_id, options_.product_id);
    return std::string(buf) + (options_.serial.empty() ? "" : ":" + options_.serial);
  }

 private:
  struct Slot {
    UsbBulkLink* link = nullptr;
    libusb_transfer* transfer = nullptr;
    std::vector<std::uint8_t> buffer;
    bool in_flight = false;
  };

  bool any_in_flight() const {
    for (const auto& s : slots_) {
      if (s->in_flight) return true;
    }
    return false;
  }

  Result<void> find_and_open() {
    libusb_device** list = nullptr;
    const ssize_t n = libusb_get_device_list(ctx_, &list);
    if (n < 0) return std::unexpected(usb_error(static_cast<int>(n), "libusb_get_device_list"));
    Result<void> out = fail(ErrorCode::kNotFound, description() + ": no such USB device");
    for (ssize_t i = 0; i < n && handle_ == nullptr; ++i) {
      libusb_device_descriptor desc{};
      if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
      if (desc.idVendor != options_.vendor_id || desc.idProduct != options_.product_id) continue;
      libusb_device_handle* h = nullptr;
      if (const int r = libusb_open(list[i], &h); r != 0) {
        out = std::unexpected(usb_error(r, description() + ": libusb_open"));
        continue;
      }
      if (!options_.serial.empty() && read_serial(h, desc) != options_.serial) {
        libusb_close(h);
        continue;
      }
      handle_ = h;
      out = {};
    }
    libusb_free_device_list(list, 1);
    return out;
  }

  static void LIBUSB_CALL on_complete(libusb_transfer* t) {
    auto* slot = static_cast<Slot*>(t->user_data);
    UsbBulkLink* self = slot->link;
    slot->in_flight = false;
    switch (t->status) {
      case LIBUSB_TRANSFER_COMPLETED:
        self->pending_.insert(self->pending_.end(), t->buffer, t->buffer + t->actual_length);
        if (!self->gone_) {
          if (const int r = libusb_submit_transfer(t); r == 0) {
            slot->in_flight = true;
          } else {
            self->gone_ = usb_error(r, self->description() + ": resubmit bulk IN");
          }
        }
        return;
      case LIBUSB_TRANSFER_CANCELLED:
        return;
      case LIBUSB_TRANSFER_NO_DEVICE:
        self->gone_ = Error{ErrorCode::kDeviceGone, self->description() + ": device unplugged"};
        return;
      default:
        self->gone_ = Error{ErrorCode::kDeviceGone,
                            self->description() + ": bulk IN failed (status " + std::to_string(t->status) + ")"};
        return;
    }
  }

  UsbBulkOptions options_;
  libusb_context* ctx_ = nullptr;
  libusb_device_handle* handle_ = nullptr;
  bool claimed_ = false;
  bool detached_ = false;
  std::vector<std::unique_ptr<Slot>> slots_;
  std::deque<std::uint8_t> pending_;
  std::optional<Error> gone_;
};

}  // namespace

std::unique_ptr<PacketLink> make_usb_bulk_link(UsbBulkOptions options) {
  return std::make_unique<UsbBulkLink>(std::move(options));
}

std::unique_ptr<Transport> make_usb_transport(UsbBulkOptions options) {
  return make_packet_transport(make_usb_bulk_link(std::move(options)));
}

Result<std::vector<UsbDeviceInfo>> enumerate_usb(std::uint16_t vendor_id, std::uint16_t product_id) {
  libusb_context* ctx = nullptr;
  if (const int r = libusb_init(&ctx); r != 0) {
    return fail(ErrorCode::kUnsupported, usb_error(r, "libusb_init").message);
  }
  libusb_device** list = nullptr;
  const ssize_t n = libusb_get_device_list(ctx, &list);
  std::vector<UsbDeviceInfo> out;
  for (ssize_t i = 0; i < n; ++i) {
    libusb_device_descriptor desc{};
    if (libusb_get_device_descriptor(list[i], &desc) != 0) continue;
    if (vendor_id != 0 && desc.idVendor != vendor_id) continue;
    if (product_id != 0 && desc.idProduct != product_id) continue;
    UsbDeviceInfo info{
        desc.idVendor, desc.idProduct, libusb_get_bus_number(list[i]), libusb_get_device_address(list[i]), {}};
    libusb_device_handle* h = nullptr;
    if (libusb_open(list[i], &h) == 0) {
      info.serial = read_serial(h, desc);
      libusb_close(h);
    }
    out.push_back(std::move(info));
  }
  if (n >= 0) libusb_free_device_list(list, 1);
  libusb_exit(ctx);
  if (n < 0) return std::unexpected(usb_error(static_cast<int>(n), "libusb_get_device_list"));
  return out;
}

}  // namespace calib::drivers
