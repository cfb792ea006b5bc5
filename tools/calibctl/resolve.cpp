// SPDX-License-Identifier: MIT
// Offline re-fit of a stored session (see resolve.hpp).
#include "resolve.hpp"

#include <cmath>
#include <limits>

#include "calib/solver/result_json.hpp"

namespace calib::calibctl {
namespace {

using nlohmann::json;

Eigen::Vector3d vec3(const json& j) {
  return {j.at(0).get<double>(), j.at(1).get<double>(), j.at(2).get<double>()};
}

// The serial of `device` (id or serial) among the session's devices; the first one when empty.
std::string serial_of(const json& doc, const std::string& device) {
  for (const auto& o : doc.value("results", json::array())) {
    if (device.empty() || o.value("id", "") == device || o.value("serial", "") == device) return o.value("serial", "");
  }
  // No outcome stored (e.g. an aborted session): the window keys are the serials.
  for (const auto& pose : doc.value("poses", json::array())) {
    const json devices = pose.value("devices", json::object());
    for (const auto& [serial, w] : devices.items()) {
      if (device.empty() || serial == device) return serial;
    }
  }
  return "";
}

}  // namespace

Result<ResolveInput> resolve_input(const json& doc, const std::string& device, const std::string& model,
                                   const std::string& method) {
  const json opts = doc.value("options", json::object());
  ResolveInput in;
  in.serial = serial_of(doc, device);
  if (in.serial.empty()) {
    return fail(ErrorCode::kNotFound,
                device.empty() ? "the session has no device with stored pose windows"
                               : "device " + device + " is not a device of this session with stored pose windows");
  }
  const std::string model_text = model.empty() ? opts.value("model", "m9") : model;
  const std::string method_text = method.empty() ? opts.value("method", "autocal") : method;
  const auto plus = model_text.find('+');
  const std::string ext = plus == std::string::npos ? "" : model_text.substr(plus);
  auto m = solver::parse_model(model_text.substr(0, plus));
  if (!m) return std::unexpected(m.error());
  if (!ext.empty() && ext != "+t") return fail(ErrorCode::kInvalidArgument, "unknown model extension " + ext);
  auto meth = solver::parse_method(method_text);
  if (!meth) return std::unexpected(meth.error());
  solver::SolveOptions& o = in.options;
  o.model = *m;
  o.method = *meth;
  o.temperature_terms = ext == "+t";
  if (!solver::pair_is_valid(o.model, o.method, o.temperature_terms)) {
    return fail(ErrorCode::kInvalidArgument, method_text + " cannot solve " + model_text);
  }
  o.g_mps2 = opts.value("g_mps2", o.g_mps2);
  o.g_source = opts.value("g_source", o.g_source);
  o.tolerance_mg = opts.value("tolerance_mg", o.tolerance_mg);
  o.robust = opts.value("robust", false);
  const json nominal = doc.value("nominal_units_per_g", json::object()).value(in.serial, json());
  if (nominal.is_number()) o.nominal_units_per_g = nominal.get<double>();
  for (const auto& pose : doc.value("poses", json::array())) {
    if (pose.value("status", "") != "done") continue;
    const json devices = pose.value("devices", json::object());
    const auto w = devices.find(in.serial);
    if (w == devices.end()) continue;
    solver::PoseWindow pw;
    pw.mean = vec3(w->at("mean"));
    for (int r = 0; r < 3; ++r) pw.cov.row(r) = vec3(w->at("cov").at(r)).transpose();
    pw.n = w->at("n").get<int>();
    const json t = w->value("temp_c", json());
    pw.temp_c = t.is_number() ? t.get<double>() : std::numeric_limits<double>::quiet_NaN();
    pw.t_start_s = w->value("t_start_s", 0.0);
    pw.t_end_s = w->value("t_end_s", 0.0);
    const json up = pose.value("gravity", json());
    if (up.is_array() && up.size() == 3) {
      const Eigen::Vector3d d = vec3(up);
      if (d.norm() > 0.5) pw.gravity_dir = d.normalized();
    }
    in.poses.push_back(pw);
  }
  if (in.poses.empty()) return fail(ErrorCode::kNotFound, "device " + in.serial + " has no done pose window");
  return in;
}

json resolve_json(const solver::CalibrationResult& r, const ResolveInput& in, const std::string& session) {
  json j = solver::result_to_json(r);
  j["input"] = "session:" + session;
  j["session"] = session;
  j["device"] = in.serial;
  for (std::size_t i = 0; i < in.poses.size() && i < j["poses"].size(); ++i) {
    j["poses"][i]["t_start_s"] = in.poses[i].t_start_s;
    j["poses"][i]["t_end_s"] = in.poses[i].t_end_s;
  }
  return j;
}

}  // namespace calib::calibctl
