// SPDX-License-Identifier: MIT
// The daemon's two clocks. Every timeout and duration (pose timeouts, the verification
// window, a session's wall_s, store thinning) uses mono_s(), which a change of the system
// clock (NTP step, an operator's `date -s`) does not move; only timestamps shown to people
// or stored as "when" (event time_s, created_s, flash audit time_s, a record's timestamp)
// use wall_s().
#pragma once

namespace calib::runtime {

// Seconds since the Unix epoch (system clock): timestamps for people.
double wall_s();
// Seconds on std::chrono::steady_clock (CLOCK_MONOTONIC): durations and deadlines.
double mono_s();

}  // namespace calib::runtime
