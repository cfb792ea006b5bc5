// SPDX-License-Identifier: MIT
// The probe chain: which family (if any) is on a port nobody named.
//
// Order (docs/drivers.md "Probe chain"):
//   1. one listening window, as long as the longest listen_ms, during which nothing is
//      written; after every read the families' listen_match() run in chain order (each within
//      its own listen_ms) and the first to match wins;
//   2. then, only if no listener matched, each family with a query in chain order: its query
//      is written (re-sent every resend_ms) and its reply_match() sees the bytes read since,
//      for at most its query_ms. A family may have both (x-IMU3: data messages, then ping).
// Chain order: families that claim the port (USB vendor/product id or a port pattern) first,
// then the list order (most specific first). Families with neither probe are never probed.
// The total time is bounded by the longest listen_ms plus the sum of the query_ms.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "calib/drivers/family.hpp"
#include "calib/drivers/transport.hpp"

namespace calib::drivers {

// What is known about a port before anything is read from it.
struct PortHints {
  std::string path;                 // matched against FamilyDescriptor::port_patterns
  std::uint16_t usb_vendor_id = 0;  // 0: unknown
  std::uint16_t usb_product_id = 0;
};

struct ProbeAttempt {
  std::string family;
  std::string outcome;  // "match", "no match", "port gone: …", "write failed: …"
  int elapsed_ms = 0;
  std::size_t bytes = 0;  // bytes seen in this probe's window
};

struct Identification {
  const FamilyDescriptor* family = nullptr;  // nullptr: no family recognised the port
  std::vector<ProbeAttempt> attempts;
  bool gone = false;  // the port vanished while being probed
  // One line for the operator: "text-stream: no match (listened 600 ms, 12 bytes); calibd-wire: …"
  std::string summary() const;
};

struct ProbeOrder {
  std::vector<const FamilyDescriptor*> listeners;  // step 1, in chain order
  std::vector<const FamilyDescriptor*> queriers;   // step 2, in chain order
};
// The families of `families` in chain order for a port with `hints`.
ProbeOrder probe_order(FamilyList families, const PortHints& hints);

// Runs the chain on an open transport. Bytes read are consumed (the family resynchronises).
Identification identify_port(Transport& transport, FamilyList families, const PortHints& hints);

}  // namespace calib::drivers
