// SPDX-License-Identifier: MIT
// Human-mode presentation of a session's event stream (calibrate and watch): a picture
// per new prompt, a stillness / collection bar redrawn in place on a tty (plain, rate-
// limited lines otherwise), readable retry reasons, per-device outcomes.
#pragma once

#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>
#include <string>

namespace calib::calibctl {

// "moved_during_collection" → "the fixture moved while collecting: hold it still".
std::string describe_retry_reason(const std::string& reason);
// What a retry line says: the daemon's detail when it sent one (it names the reason and the
// numbers), else describe_retry_reason — never both, which said the same thing twice.
std::string retry_text(const nlohmann::json& retry);

class EventPrinter {
 public:
  EventPrinter(std::FILE* out, bool tty) : out_(out), tty_(tty) {}
  void on_event(const nlohmann::json& event);
  // Ends a bar line being redrawn in place (before other output).
  void end_bar();
  // Last outcome reported per device (device_done events).
  const std::map<std::string, nlohmann::json>& outcomes() const { return outcomes_; }

 private:
  void print_line(const std::string& line);
  void show_progress(const nlohmann::json& prompt, const std::string& state);

  std::FILE* out_;
  bool tty_;
  bool bar_open_ = false;
  int last_prompt_index_ = -1;
  int last_plain_still_ = -1;  // stillness / progress quarter last printed (non-tty)
  int last_plain_progress_ = -1;
  std::string last_state_;
  std::map<std::string, nlohmann::json> outcomes_;
};

}  // namespace calib::calibctl
