// SPDX-License-Identifier: MIT
// calibctl argument interpretation (see ui_args.hpp).
#include "ui_args.hpp"

#include <cmath>
#include <fstream>
#include <sstream>

namespace calib::calibctl {
namespace {

Result<nlohmann::json> make_pose(const nlohmann::json& gravity, std::string label, std::size_t index) {
  if (!gravity.is_array() || gravity.size() != 3) {
    return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(index + 1) + ": gravity must be [x, y, z]");
  }
  double v[3];
  for (std::size_t i = 0; i < 3; ++i) {
    if (!gravity[i].is_number())
      return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(index + 1) + ": non-numeric gravity");
    v[i] = gravity[i].get<double>();
  }
  const double n = std::sqrt(v[0] * v[0] + v[1] * v[1] + v[2] * v[2]);
  if (!std::isfinite(n) || n < 1e-9) {
    return fail(ErrorCode::kInvalidArgument, "pose " + std::to_string(index + 1) + ": gravity has no direction");
  }
  if (label.empty()) label = "pose " + std::to_string(index + 1);
  return nlohmann::json{{"gravity", {v[0] / n, v[1] / n, v[2] / n}}, {"label", std::move(label)}};
}

}  // namespace

Result<nlohmann::json> parse_plan_text(const std::string& content) {
  nlohmann::json poses = nlohmann::json::array();
  auto parsed = nlohmann::json::parse(content, nullptr, false);
  if (!parsed.is_discarded()) {
    const nlohmann::json* list = &parsed;
    if (parsed.is_object() && parsed.contains("poses")) list = &parsed["poses"];
    if (!list->is_array()) return fail(ErrorCode::kInvalidArgument, "plan file: expected an array of poses");
    for (std::size_t i = 0; i < list->size(); ++i) {
      const auto& p = (*list)[i];
      if (!p.is_object())
        return fail(ErrorCode::kInvalidArgument, "plan file: pose " + std::to_string(i + 1) + " is not an object");
      auto pose = make_pose(p.value("gravity", nlohmann::json()), p.value("label", std::string()), i);
      if (!pose) return std::unexpected(pose.error());
      poses.push_back(std::move(*pose));
    }
  } else {
    std::istringstream in(content);
    std::string line;
    while (std::getline(in, line)) {
      if (auto hash = line.find('#'); hash != std::string::npos) line.erase(hash);
      std::istringstream ls(line);
      double x, y, z;
      if (!(ls >> x)) continue;  // blank or comment line
      if (!(ls >> y >> z)) return fail(ErrorCode::kInvalidArgument, "plan file: expected 'x y z [label]' in: " + line);
      std::string label;
      std::getline(ls >> std::ws, label);
      while (!label.empty() && std::isspace(static_cast<unsigned char>(label.back()))) label.pop_back();
      auto pose = make_pose({x, y, z}, label, poses.size());
      if (!pose) return std::unexpected(pose.error());
      poses.push_back(std::move(*pose));
    }
  }
  if (poses.empty()) return fail(ErrorCode::kInvalidArgument, "plan file has no poses");
  return nlohmann::json{{"plan", "custom"}, {"poses", std::move(poses)}};
}

Result<nlohmann::json> parse_plan_argument(const std::string& arg) {
  if (arg == "6" || arg == "12" || arg == "18" || arg == "26") return nlohmann::json{{"plan", arg}};
  std::ifstream in(arg);
  if (!in) return fail(ErrorCode::kNotFound, "--plan: not 6, 12, 18, 26 or a readable file: " + arg);
  std::stringstream ss;
  ss << in.rdbuf();
  return parse_plan_text(ss.str());
}

Result<std::string> parse_rig_spec(const std::string& spec) {
  constexpr std::string_view kPrefix = "unix:";
  if (spec.rfind(kPrefix, 0) != 0 || spec.size() == kPrefix.size()) {
    return fail(ErrorCode::kInvalidArgument, "--rig: expected unix:PATH, got '" + spec + "'");
  }
  return spec.substr(kPrefix.size());
}

WriteConsent confirm_write(bool yes_flag, bool stdin_is_tty, const std::string& question,
                           const std::function<std::string(const std::string&)>& ask) {
  if (yes_flag) return WriteConsent::kGranted;
  if (!stdin_is_tty) return WriteConsent::kNoTty;
  std::string answer = ask(question + " [y/N] ");
  while (!answer.empty() && std::isspace(static_cast<unsigned char>(answer.back()))) answer.pop_back();
  return (answer == "y" || answer == "Y" || answer == "yes" || answer == "YES") ? WriteConsent::kGranted
                                                                                : WriteConsent::kDeclined;
}

}  // namespace calib::calibctl
