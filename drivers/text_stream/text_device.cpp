// SPDX-License-Identifier: MIT
// The text-stream device class. Problem: a read-only text source has no framing but
// newlines, no sequence numbers and no identity, and hobby sketches print their own layouts
// (six columns, i2cdevlib "a/g:", labelled "ax:… ay:…"; recognise_text_line()). The reader
// thread assembles lines (a line longer than kMaxLine is discarded up to its newline and
// counted), recognises and converts
// each, numbers accepted samples itself (so sequence gaps are always 0: loss upstream of
// the host is invisible in this family, which docs/drivers.md states) and pushes them into
// the ring while streaming. The first recognised layout is named in Identity::model
// ("text-stream (ax,ay,az,gx,gy,gz)"); when lines are recognised but none converts in the
// configured units (raw counts sent without units=counts), opening fails with the layout and
// text_units_hint() on the median of the first lines; when no line is in a known layout, it
// fails with how many lines were read and the first of them (escaped), so discovery and
// `calibctl devices` (unrecognised) report why. Survives: torn first line, CRLF, junk
// lines (counted as rejected), EOF or hang-up (reported gone, with the reason), a full ring (counted overrun). The
// reader thread, ring port, statistics and the unsupported calibration operations come from StreamingDevice.
#include <algorithm>
#include <array>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <vector>

#include "calib/drivers/device_strings.hpp"
#include "calib/drivers/streaming_device.hpp"
#include "calib/drivers/text_stream.hpp"

namespace calib::drivers {
namespace {

constexpr std::size_t kMaxLine = 256;
constexpr std::size_t kHintLines = 9;  // lines whose median feeds text_units_hint()

class TextStreamDevice final : public StreamingDevice {
 public:
  TextStreamDevice(std::unique_ptr<Transport> transport, TextStreamOptions options)
      : StreamingDevice(std::move(transport), "text-stream"), options_(std::move(options)) {
    set_identity(Identity{"text-stream", options_.vendor, options_.model, options_.serial, ""});
    caps_.counts_per_g = text_counts_per_g(options_.format);
    caps_.rate_hz = options_.rate_hz;
    if (options_.rate_hz != 0) caps_.rates_hz = {options_.rate_hz};
  }
  ~TextStreamDevice() override { stop_reader(); }

  Result<void> start() {
    t0_ = std::chrono::steady_clock::now();
    if (auto r = start_reader(); !r) return r;
    if (options_.probe_timeout_ms <= 0) return {};
    std::unique_lock lock(probe_mutex_);
    const bool ok = probe_cv_.wait_for(lock, std::chrono::milliseconds(options_.probe_timeout_ms),
                                       [this] { return lines_ok_ > 0 || gone(); });
    if (layout_) {
      Identity id = identity_;
      id.model = options_.model + " (" + std::string(text_layout_name(*layout_)) + ")";
      set_identity(std::move(id));
    }
    if (lines_ok_ > 0) return {};
    if (ok && gone())
      return fail(ErrorCode::kDeviceGone, name() + ": gone before the first sample line (" + gone_reason() + ")");
    std::string why = name() + ": no parsable sample line within " + std::to_string(options_.probe_timeout_ms) + " ms";
    if (layout_) {
      why += " (" + std::to_string(seen_.size()) + " " + std::string(text_layout_name(*layout_)) +
             " line(s) recognised, none convertible in the configured units";
      if (auto hint = text_units_hint(median_seen(), options_.format)) why += ": " + *hint;
      why += ")";
    } else if (unknown_lines_ > 0) {
      why += " (" + std::to_string(unknown_lines_) +
             " line(s) read, none in a known layout (ax,ay,az; t,ax,ay,az; six columns; i2cdevlib a/g; ax:… "
             "labels); the first: \"" +
             clean_device_string(first_unknown_, 48).text + "\")";
    }
    return fail(ErrorCode::kTimeout, why);
  }

 private:
  void on_gone(const Error&) override {
    std::lock_guard lock(probe_mutex_);
    probe_cv_.notify_all();
  }

  void on_bytes(std::span<const std::uint8_t> bytes) override {
    for (std::uint8_t b : bytes) on_byte(static_cast<char>(b));
  }

  void on_byte(char c) {
    if (c != '\n') {
      if (line_.size() < kMaxLine) {
        line_.push_back(c);
      } else {
        overlong_ = true;
        add_discarded(1);
      }
      return;
    }
    if (overlong_) {
      add_discarded(line_.size() + 1);
      add_rejected(1);
    } else {
      on_line(line_);
    }
    line_.clear();
    overlong_ = false;
  }

  void on_line(std::string_view text) {
    auto recognised = recognise_text_line(text);
    if (!recognised) {
      if (recognised.error().code != ErrorCode::kNotFound) {
        add_rejected(1);
        if (lines_ok_ == 0) remember_unknown(text);
      }
      return;
    }
    const TextLine& parsed = recognised->line;
    if (lines_ok_ == 0) remember(*recognised);
    auto accel = text_accel_to_fixed(parsed, options_.format);
    if (!accel) {
      add_rejected(1);
      return;
    }
    push(parsed, *accel);
    if (lines_ok_ == 0) {  // after push: a line seen during the probe never reaches a ring
      std::lock_guard lock(probe_mutex_);
      lines_ok_ = 1;
      probe_cv_.notify_all();
    }
  }

  // Until the first convertible line: the layout and the first kHintLines accel values.
  void remember(const RecognisedLine& r) {
    std::lock_guard lock(probe_mutex_);
    if (!layout_) layout_ = r.layout;
    if (seen_.size() < kHintLines) seen_.push_back(r.line.accel);
  }

  void remember_unknown(std::string_view text) {
    std::lock_guard lock(probe_mutex_);
    if (unknown_lines_++ == 0) first_unknown_ = std::string(text.substr(0, 64));
  }

  std::array<double, 3> median_seen() const {  // caller holds probe_mutex_
    std::array<double, 3> m{};
    for (std::size_t axis = 0; axis < 3; ++axis) {
      std::vector<double> v;
      v.reserve(seen_.size());
      for (const auto& a : seen_) v.push_back(a[axis]);
      std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
      m[axis] = v[v.size() / 2];
    }
    return m;
  }

  void push(const TextLine& parsed, const std::array<std::int32_t, 3>& accel) {
    if (!streaming()) return;
    Sample s;
    s.seq = next_seq_++;
    s.accel = accel;
    auto t = text_time_to_us(parsed, options_.format);
    s.t_us =
        t ? *t
          : static_cast<std::uint64_t>(
                std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::steady_clock::now() - t0_).count());
    push_sample(s);
  }

  TextStreamOptions options_;
  std::chrono::steady_clock::time_point t0_;

  std::mutex probe_mutex_;
  std::condition_variable probe_cv_;
  int lines_ok_ = 0;                         // guarded by probe_mutex_ for the waiter; written once by the reader
  std::optional<TextLayout> layout_;         // guarded by probe_mutex_
  std::vector<std::array<double, 3>> seen_;  // guarded by probe_mutex_
  std::size_t unknown_lines_ = 0;            // guarded by probe_mutex_: lines in no layout
  std::string first_unknown_;                // guarded by probe_mutex_

  // Reader thread only.
  std::string line_;
  bool overlong_ = false;
  std::uint32_t next_seq_ = 0;
};

}  // namespace

Result<void> check_text_stream_options(const TextStreamOptions& options) {
  if (options.serial.empty()) {
    return fail(ErrorCode::kInvalidArgument, "text-stream: a serial number must be configured (serial=...)");
  }
  if (options.format.units == TextUnits::kCounts && !(options.format.counts_per_g > 0.0)) {
    return fail(ErrorCode::kInvalidArgument, "text-stream: units=counts needs counts_per_g=...");
  }
  return {};
}

Result<std::unique_ptr<Device>> open_text_stream_device(std::unique_ptr<Transport> transport,
                                                        TextStreamOptions options) {
  if (!transport) return fail(ErrorCode::kInvalidArgument, "text-stream: no transport");
  if (auto ok = check_text_stream_options(options); !ok) return std::unexpected(ok.error());
  auto dev = std::make_unique<TextStreamDevice>(std::move(transport), std::move(options));
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace calib::drivers
