// SPDX-License-Identifier: MIT
// Passive HEARTBEAT classifier (see probe.hpp).
#include "mavlink/probe.hpp"

#include "mavlink/messages.hpp"

namespace calib::drivers::mavlink {

ProbeResult Probe::feed(std::span<const std::uint8_t> bytes) {
  if (result_.verdict != ProbeVerdict::kNeedMore) return result_;
  seen_ += bytes.size();
  parser_.feed(bytes, [&](const Frame& f) {
    if (result_.verdict != ProbeVerdict::kNeedMore || f.msgid != kHeartbeat) return;
    auto hb = decode_heartbeat(f);
    if (!hb || hb->autopilot == kAutopilotInvalid || hb->type == kMavTypeGcs) return;
    result_.sysid = f.sysid;
    result_.compid = f.compid;
    result_.autopilot = hb->autopilot;
    result_.vehicle_type = hb->type;
    result_.version = f.version;
    result_.verdict = hb->autopilot == kAutopilotArduPilot ? ProbeVerdict::kArduPilot
                      : hb->autopilot == kAutopilotPx4     ? ProbeVerdict::kPx4
                                                           : ProbeVerdict::kOtherAutopilot;
  });
  if (result_.verdict == ProbeVerdict::kNeedMore && parser_.stats().frames == 0 && seen_ >= budget_) {
    result_.verdict = ProbeVerdict::kNotMavlink;
  }
  return result_;
}

}  // namespace calib::drivers::mavlink
