// SPDX-License-Identifier: MIT
// Event type names (see session_events.hpp).
#include "calib/session/session_events.hpp"

#include <array>
#include <utility>

namespace calib::session {
namespace {
constexpr std::array<std::pair<EventType, std::string_view>, 15> kNames = {{
    {EventType::kState, "state"},
    {EventType::kPrompt, "prompt"},
    {EventType::kProgress, "progress"},
    {EventType::kRetry, "retry"},
    {EventType::kPoseDone, "pose_done"},
    {EventType::kPoseSkipped, "pose_skipped"},
    {EventType::kPoseRedo, "pose_redo"},
    {EventType::kSolved, "solved"},
    {EventType::kWritten, "written"},
    {EventType::kVerified, "verified"},
    {EventType::kDeviceDone, "device_done"},
    {EventType::kDevicePaused, "device_paused"},
    {EventType::kDeviceResumed, "device_resumed"},
    {EventType::kLog, "log"},
    {EventType::kFinished, "finished"},
}};
}  // namespace

std::string_view event_type_name(EventType t) noexcept {
  for (const auto& [type, name] : kNames) {
    if (type == t) return name;
  }
  return "log";
}

}  // namespace calib::session
