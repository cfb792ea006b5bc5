// SPDX-License-Identifier: MIT
// A test-only device family, "test-line", added the way drivers/_template/README.md says: one
// file with a descriptor and a StreamingDevice, one line in a family list (the test's
// with_families). Its protocol is a trivial line protocol:
//   host → device: "ID?\n" (identify), "START\n", "STOP\n"
//   device → host: "LINEDEV <serial>\n" (answer to ID?), "D <seq> <ax> <ay> <az>\n" (a sample)
// Probe: a query ("ID?\n"), matched by a "LINEDEV " line. Survives: torn and junk lines
// (counted as rejected), a device that never answers ID? (open fails after probe_ms).
#include <array>
#include <charconv>
#include <condition_variable>
#include <mutex>
#include <string_view>

#include "calib/drivers/family.hpp"
#include "calib/drivers/streaming_device.hpp"

namespace calib::drivers::test_line {
namespace {

constexpr std::string_view kQuery = "ID?\n";
constexpr std::string_view kAnswer = "LINEDEV ";

class LineDevice final : public StreamingDevice {
 public:
  LineDevice(std::unique_ptr<Transport> transport, int probe_ms)
      : StreamingDevice(std::move(transport), "test-line"), probe_ms_(probe_ms) {
    identity_.vendor = "test";
    identity_.model = "line";
    caps_.counts_per_g = 1000.0;
  }
  ~LineDevice() override { stop_reader(); }

  Result<void> start() {
    if (auto r = start_reader(); !r) return r;
    if (auto w = send(kQuery); !w) return w;
    std::unique_lock lock(mutex_);
    if (!cv_.wait_for(lock, std::chrono::milliseconds(probe_ms_), [this] { return !serial_.empty() || gone(); }) ||
        serial_.empty()) {
      return fail(ErrorCode::kTimeout, name() + ": no LINEDEV answer within " + std::to_string(probe_ms_) + " ms");
    }
    identity_.serial = serial_;
    return {};
  }

 private:
  Result<void> send(std::string_view text) {
    return transport().write(
        std::span<const std::uint8_t>(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()), 200);
  }
  Result<void> on_stream_start() override { return send("START\n"); }
  Result<void> on_stream_stop() override { return send("STOP\n"); }

  void on_bytes(std::span<const std::uint8_t> bytes) override {
    for (std::uint8_t b : bytes) {
      if (b != '\n') {
        if (line_.size() < 128) line_.push_back(static_cast<char>(b));
        continue;
      }
      on_line(line_);
      line_.clear();
    }
  }

  void on_line(std::string_view line) {
    if (line.starts_with(kAnswer)) {
      std::lock_guard lock(mutex_);
      serial_ = std::string(line.substr(kAnswer.size()));
      cv_.notify_all();
      return;
    }
    if (!line.starts_with("D ")) {
      add_rejected(1);
      return;
    }
    line.remove_prefix(2);
    std::array<std::int64_t, 4> v{};
    for (auto& x : v) {
      while (line.starts_with(' ')) line.remove_prefix(1);
      auto [p, ec] = std::from_chars(line.data(), line.data() + line.size(), x);
      if (ec != std::errc()) {
        add_rejected(1);
        return;
      }
      line.remove_prefix(static_cast<std::size_t>(p - line.data()));
    }
    Sample s;
    s.seq = static_cast<std::uint32_t>(v[0]);
    s.accel = {static_cast<std::int32_t>(v[1]), static_cast<std::int32_t>(v[2]), static_cast<std::int32_t>(v[3])};
    push_sample(s);
  }

  void on_gone(const Error&) override {
    std::lock_guard lock(mutex_);
    cv_.notify_all();
  }

  int probe_ms_;
  std::mutex mutex_;
  std::condition_variable cv_;
  std::string serial_;
  std::string line_;  // reader thread only
};

constexpr std::array<OptionSpec, 1> kOptions = {{
    {"probe_ms", OptionType::kInteger, "500", "wait this long for the LINEDEV answer when opening"},
}};

std::size_t query(std::span<std::uint8_t> out) {
  std::copy(kQuery.begin(), kQuery.end(), out.begin());
  return kQuery.size();
}

bool match(std::span<const std::uint8_t> received) {
  const std::string_view text(reinterpret_cast<const char*>(received.data()), received.size());
  const std::size_t at = text.find(kAnswer);
  return at != std::string_view::npos && text.find('\n', at) != std::string_view::npos;
}

Result<std::unique_ptr<Device>> open(std::unique_ptr<Transport> transport, const FamilyOptions& options) {
  auto dev = std::make_unique<LineDevice>(std::move(transport), options.integer("probe_ms"));
  if (auto r = dev->start(); !r) return std::unexpected(r.error());
  return std::unique_ptr<Device>(std::move(dev));
}

}  // namespace

extern const FamilyDescriptor kFamily;
const FamilyDescriptor kFamily{
    .name = "test-line",
    .summary = "test-only trivial line protocol (ID? / LINEDEV / D lines)",
    .options = kOptions,
    .probe = {.query = &query, .reply_match = &match, .query_ms = 300},
    .open = &open,
};

}  // namespace calib::drivers::test_line
