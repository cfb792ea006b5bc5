// SPDX-License-Identifier: MIT
// What a session reports while it runs, as typed values: the session decides what happened,
// the control layer (service/event_json.hpp) alone decides how an io.calibd Event looks.
// The type names cross the socket and the store, so they are append-only.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "calib/session/session_types.hpp"

namespace calib::session {

enum class EventType {
  kState,     // the session state changed
  kPrompt,    // the operator should bring the fixture to `prompt`
  kProgress,  // collection progress of the prompted pose (at most 4 per second)
  kRetry,     // an orientation or a collection was refused (`retry`)
  kPoseDone,
  kPoseSkipped,
  kPoseRedo,
  kSolved,        // one device solved (`outcome`)
  kWritten,       // one device's flash write finished (`outcome`)
  kVerified,      // one device's verification pose finished (`outcome`)
  kDeviceDone,    // one device's final outcome
  kDevicePaused,  // a device is gone; the session waits for it
  kDeviceResumed,
  kLog,       // operator information (`message`)
  kFinished,  // the last event of a session
};
std::string_view event_type_name(EventType t) noexcept;  // "state", "prompt", ..., "finished"

// The prompt for one planned pose, as the operator's UI shows it.
struct Prompt {
  int pose_index = 0;
  std::size_t pose_count = 0;
  Eigen::Vector3d target_gravity = Eigen::Vector3d::UnitZ();
  std::string label;
  std::string picture;       // "+z", "-x", ...: the axis pointing up
  std::vector<int> pending;  // pose indices still to collect
  double stillness = 0.0;    // 0..1
  double progress = 0.0;     // 0..1 of the collection
  std::optional<Eigen::Vector3d> measured_gravity;
  std::optional<int> matched_pose_index;
};

struct Retry {
  std::string reason;  // moved_during_collection, samples_lost, off_plan, already_done, devices_disagree,
                       // not_still_timeout, too_noisy
  std::string detail;
  std::optional<int> closest_pose_index;
  std::optional<double> angle_deg;
  // too_noisy: measured noise σ on `axis` ("x", "y", "z") and the highest still limit, m/s²
  std::optional<double> noise_mps2;
  std::optional<double> threshold_mps2;
  std::optional<std::string> axis;
};

struct SessionEvent {
  EventType type = EventType::kLog;
  std::uint64_t seq = 0;                         // strictly increasing per session, from 1
  SessionState state = SessionState::kStarting;  // after the event
  double time_s = 0.0;                           // wall clock
  std::optional<int> pose_index;
  std::optional<Prompt> prompt;
  std::optional<Retry> retry;
  std::optional<std::string> device;  // slot id
  std::optional<DeviceOutcome> outcome;
  std::optional<std::string> message;
  std::optional<std::string> abort_reason;  // set once the session was aborted (Session::abort)
};

}  // namespace calib::session
