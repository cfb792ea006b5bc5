// SPDX-License-Identifier: MIT
// The probe chain (see probe_chain.hpp). Problem: an unknown port may hold any family's
// device, garbage, or nothing; a probe that writes first can upset a device of another
// family (a flight controller, a console), and a silent port must not hold discovery up.
// Survives: silent ports (every window ends at its budget), garbage (no match), a device of
// another family (its own match fails; the bytes it sent do not leak into the next query's
// window), the port vanishing mid-probe (chain stops, reported gone), a query write that
// times out (that family is skipped, the chain goes on).
#include "calib/drivers/probe_chain.hpp"

#include <fnmatch.h>

#include <algorithm>
#include <array>
#include <chrono>

namespace calib::drivers {
namespace {

using Clock = std::chrono::steady_clock;

constexpr std::size_t kMaxProbeBytes = 64 * 1024;  // enough for any match; older bytes are dropped

int ms_since(Clock::time_point t0) {
  return static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(Clock::now() - t0).count());
}

bool claims(const FamilyDescriptor& f, const PortHints& hints) {
  for (const auto& id : f.usb_ids) {
    if (hints.usb_vendor_id != 0 && id.vendor_id == hints.usb_vendor_id &&
        (id.product_id == 0 || id.product_id == hints.usb_product_id)) {
      return true;
    }
  }
  for (auto pattern : f.port_patterns) {
    if (!hints.path.empty() && ::fnmatch(std::string(pattern).c_str(), hints.path.c_str(), 0) == 0) return true;
  }
  return false;
}

// Reads what is available into `buf` (bounded); false when the port is gone.
bool read_some(Transport& t, std::vector<std::uint8_t>& buf, int wait_ms, std::string& error) {
  auto ready = wait_readable(t, -1, std::max(0, wait_ms));
  if (!ready) {
    error = ready.error().message;
    return false;
  }
  if (!*ready) return true;
  std::array<std::uint8_t, 4096> chunk{};
  auto n = t.read(chunk);
  if (!n) {
    error = n.error().message;
    return false;
  }
  buf.insert(buf.end(), chunk.begin(), chunk.begin() + static_cast<std::ptrdiff_t>(*n));
  if (buf.size() > kMaxProbeBytes) buf.erase(buf.begin(), buf.end() - static_cast<std::ptrdiff_t>(kMaxProbeBytes));
  return true;
}

}  // namespace

std::string Identification::summary() const {
  std::string out;
  for (const auto& a : attempts) {
    if (!out.empty()) out += "; ";
    out += a.family + ": " + a.outcome + " (" + std::to_string(a.elapsed_ms) + " ms, " + std::to_string(a.bytes) +
           " bytes)";
  }
  return out.empty() ? "no family has a probe" : out;
}

namespace {

std::vector<const FamilyDescriptor*> ordered(FamilyList families, const PortHints& hints,
                                             bool (ProbeSpec::*has)() const) {
  std::vector<const FamilyDescriptor*> out;
  for (bool claimed : {true, false}) {
    for (const FamilyDescriptor* f : families) {
      if ((f->probe.*has)() && claims(*f, hints) == claimed) out.push_back(f);
    }
  }
  return out;
}

}  // namespace

ProbeOrder probe_order(FamilyList families, const PortHints& hints) {
  return {ordered(families, hints, &ProbeSpec::listens), ordered(families, hints, &ProbeSpec::queries)};
}

Identification identify_port(Transport& transport, FamilyList families, const PortHints& hints) {
  Identification id;
  const ProbeOrder order = probe_order(families, hints);
  const auto& listeners = order.listeners;
  int window_ms = 0;
  for (const auto* f : listeners) window_ms = std::max(window_ms, f->probe.listen_ms);
  std::vector<std::uint8_t> buf;
  std::string error;
  if (!listeners.empty()) {
    const auto t0 = Clock::now();
    bool alive = true;
    while (alive && ms_since(t0) < window_ms) {
      alive = read_some(transport, buf, std::min(50, window_ms - ms_since(t0)), error);
      for (const auto* f : listeners) {
        if (ms_since(t0) > f->probe.listen_ms) continue;  // this listener's own budget is over
        if (!f->probe.listen_match(buf)) continue;
        id.attempts.push_back({std::string(f->name), "match", ms_since(t0), buf.size()});
        id.family = f;
        return id;
      }
    }
    for (const auto* f : listeners) {
      id.attempts.push_back({std::string(f->name), alive ? "no match" : "port gone: " + error,
                             std::min(ms_since(t0), f->probe.listen_ms), buf.size()});
    }
    if (!alive) {
      id.gone = true;
      return id;
    }
  }
  for (const auto* f : order.queriers) {
    buf.clear();  // another family's bytes must not match this one
    std::array<std::uint8_t, 512> query{};
    const std::size_t n = f->probe.query(query);
    const auto t0 = Clock::now();
    auto last_send = t0;
    auto w = transport.write(std::span<const std::uint8_t>(query.data(), n), f->probe.query_ms);
    if (!w && w.error().code != ErrorCode::kDeviceGone) {  // e.g. flow control holds the line
      id.attempts.push_back({std::string(f->name), "write failed: " + w.error().message, ms_since(t0), 0});
      continue;
    }
    bool alive = static_cast<bool>(w);
    if (!w) error = w.error().message;
    bool matched = false;
    while (alive && !matched && ms_since(t0) < f->probe.query_ms) {
      alive = read_some(transport, buf, std::min(50, f->probe.query_ms - ms_since(t0)), error);
      matched = alive && f->probe.reply_match(buf);
      if (alive && !matched && f->probe.resend_ms > 0 && ms_since(last_send) >= f->probe.resend_ms &&
          ms_since(t0) + f->probe.resend_ms <= f->probe.query_ms) {
        last_send = Clock::now();
        auto again = transport.write(std::span<const std::uint8_t>(query.data(), n), f->probe.query_ms);
        if (!again) {
          alive = false;
          error = again.error().message;
        }
      }
    }
    id.attempts.push_back({std::string(f->name),
                           matched ? "match"
                           : alive ? "no match"
                                   : "port gone: " + error,
                           ms_since(t0), buf.size()});
    if (matched) {
      id.family = f;
      return id;
    }
    if (!alive) {
      id.gone = true;
      return id;
    }
  }
  return id;
}

}  // namespace calib::drivers
