// SPDX-License-Identifier: MIT
// Human-mode event presentation (see ui_events.hpp).
#include "ui_events.hpp"

#include <fmt/format.h>

#include <cmath>

#include "ui_render.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

constexpr int kBarWidth = 20;

Vec3 vec3_of(const json& j) {
  Vec3 v{0, 0, 0};
  if (j.is_array() && j.size() == 3) {
    for (std::size_t i = 0; i < 3; ++i) v[i] = j[i].is_number() ? j[i].get<double>() : 0.0;
  }
  return v;
}

int quarter(double f) {
  return std::isfinite(f) ? static_cast<int>(std::floor(std::clamp(f, 0.0, 1.0) * 4.0)) : 0;
}

}  // namespace

std::string describe_retry_reason(const std::string& reason) {
  if (reason == "moved_during_collection")
    return "the fixture moved while collecting: hold it still (collection restarts)";
  if (reason == "off_plan") return "this orientation is not one of the pending poses";
  if (reason == "already_done") return "this pose is already done: turn to another one";
  if (reason == "not_still_timeout") return "no still, matching pose in time";
  if (reason == "too_noisy") return "still, but vibrating: isolate the fixture";
  if (reason == "devices_disagree") return "the devices on the fixture disagree about the orientation";
  if (reason == "samples_lost") return "samples were lost during collection (collection restarts)";
  return reason;
}

std::string retry_text(const json& retry) {
  // The daemon's detail is a whole sentence that already says what happened (and usually
  // what to do); the generic description is only for a retry without one.
  const std::string detail = retry.value("detail", "");
  return detail.empty() ? describe_retry_reason(retry.value("reason", "?")) : detail;
}

void EventPrinter::end_bar() {
  if (bar_open_) {
    std::fputc('\n', out_);
    bar_open_ = false;
  }
}

void EventPrinter::print_line(const std::string& line) {
  end_bar();
  std::fprintf(out_, "%s\n", terminal_safe(line).c_str());
  std::fflush(out_);
}

void EventPrinter::show_progress(const json& prompt, const std::string& state) {
  const double still = prompt.value("stillness", 0.0);
  const double progress = prompt.value("progress", 0.0);
  const std::string line = render_progress_line(still, progress, kBarWidth) + "  " + terminal_safe(state);
  if (tty_) {
    std::fprintf(out_, "\r%s\033[K", line.c_str());
    std::fflush(out_);
    bar_open_ = true;
    return;
  }
  const int qs = quarter(still);
  const int qp = quarter(progress);
  if (qs != last_plain_still_ || qp != last_plain_progress_) {
    last_plain_still_ = qs;
    last_plain_progress_ = qp;
    print_line(line);
  }
}

void EventPrinter::on_event(const json& ev) {
  const std::string type = ev.value("type", "");
  const std::string state = ev.value("state", "");
  const std::string device = ev.value("device", json()).is_string() ? ev["device"].get<std::string>() : "";
  if (type == "prompt" || type == "progress") {
    const json prompt = ev.value("prompt", json::object());
    const int index = prompt.value("pose_index", -1);
    if (type == "prompt" || index != last_prompt_index_) {
      end_bar();
      std::fprintf(out_, "\n%s",
                   render_pose_picture(vec3_of(prompt.value("target_gravity", json())), prompt.value("label", "?"),
                                       index, prompt.value("pose_count", 0))
                       .c_str());
      if (type == "prompt" && ev.value("message", json()).is_string()) {
        std::fprintf(out_, "  %s\n", ev["message"].get<std::string>().c_str());  // e.g. already in a pending pose
      }
      const json pending = prompt.value("pending", json::array());
      if (pending.size() > 1) {
        std::fprintf(out_, "  (any pending pose is accepted: %zu left)\n", pending.size());
      }
      last_prompt_index_ = index;
      last_plain_still_ = last_plain_progress_ = -1;
    }
    show_progress(prompt, state);
    return;
  }
  if (type == "retry") {
    print_line("  ↻ retry: " + retry_text(ev.value("retry", json::object())));
    last_plain_still_ = last_plain_progress_ = -1;
    return;
  }
  const json pose = ev.value("pose_index", json());
  const std::string pose_text = pose.is_number() ? std::to_string(pose.get<int>() + 1) : "?";
  if (type == "pose_done") {
    print_line("  ✓ pose " + pose_text + " collected");
  } else if (type == "pose_skipped") {
    print_line("  ↷ pose " + pose_text + " skipped");
  } else if (type == "pose_redo") {
    print_line("  ↺ pose " + pose_text + " will be collected again");
  } else if (type == "state") {
    if (state != last_state_ && state != "waiting_still" && state != "collecting") print_line("  [" + state + "]");
  } else if (type == "solved" || type == "written" || type == "verified") {
    const json o = ev.value("outcome", json::object());
    std::string line = "  " + device + ": " + type;
    if (type == "solved" && o.value("result", json()).is_object()) {
      line += o["result"].value("accepted", false) ? " (accepted)" : " (rejected)";
    }
    if (type == "written" && o.value("generation", json()).is_number())
      line += ", generation " + o["generation"].dump();
    if (type == "verified") line += o.value("verified", false) ? " ✓" : " ✗";
    if (o.value("error", json()).is_string()) line += " — " + o["error"].get<std::string>();
    print_line(line);
  } else if (type == "device_done") {
    const json o = ev.value("outcome", json::object());
    outcomes_[o.value("id", device)] = o;
    print_line("  " + o.value("id", device) + ": done" +
               (o.value("error", json()).is_string() ? " — ERROR: " + o["error"].get<std::string>() : ""));
  } else if (type == "device_paused") {
    print_line("  ⏸ " + device + " paused (unplugged?); the session resumes when it is back");
  } else if (type == "device_resumed") {
    print_line("  ▶ " + device + " resumed");
  } else if (type == "finished") {
    print_line("  session " + ev.value("session", "") + " finished: " + state);
  } else if (type == "log") {
    const json msg = ev.value("message", json());
    print_line("  " + (msg.is_string() ? msg.get<std::string>() : msg.dump()));
  }
  last_state_ = state;
}

}  // namespace calib::calibctl
