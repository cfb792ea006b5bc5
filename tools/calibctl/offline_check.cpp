// SPDX-License-Identifier: MIT
// calibctl check --calibration CAL.json FILE.csv: an existing calibration (the `calibctl solve`
// JSON, or what `calibctl write --from` takes) applied to the still poses of a recording of the
// same sensor. Rejects with `calibration_mismatch` when a pose's calibrated |a| misses g by more
// than the tolerance (a scale 2 % off is ≈ 20 mg on that axis), and with `pose_saturated` when
// the detector dropped a saturated still interval. Exit status: 0 accepted, 1 error or rejected.
#include <fmt/format.h>

#include <cstdio>
#include <fstream>
#include <memory>

#include "calib/solver/result_json.hpp"
#include "calib/solver/verify.hpp"
#include "offline_common.hpp"

namespace calib::calibctl {
namespace {

struct CheckArgs {
  OfflineArgs common;
  std::string calibration;
};

struct LoadedCalibration {
  solver::CalibrationResult cal;
  std::string units;  // as the solve JSON states them; empty when it does not
};

Result<LoadedCalibration> load_calibration(const std::string& path) {
  std::ifstream f(path);
  if (!f) return fail(ErrorCode::kNotFound, fmt::format("cannot open the calibration {}", path));
  const nlohmann::json j = nlohmann::json::parse(f, nullptr, false);
  if (j.is_discarded() || !j.is_object())
    return fail(ErrorCode::kInvalidArgument,
                fmt::format("{} is not a JSON object (calibctl solve --format json)", path));
  auto cal = solver::result_from_json(j);
  if (!cal) return std::unexpected(Error{cal.error().code, fmt::format("{}: {}", path, cal.error().message)});
  LoadedCalibration out{std::move(*cal), ""};
  if (const auto u = j.find("units"); u != j.end() && u->is_string()) out.units = u->get<std::string>();
  return out;
}

void print_check_error(const Error& e) {
  std::fprintf(stderr, "calibctl: %s: %s\n", std::string(error_code_name(e.code)).c_str(), e.message.c_str());
}

int run_check(const CheckArgs& a) {
  auto loaded = load_calibration(a.calibration);
  if (!loaded) {
    print_check_error(loaded.error());
    return 1;
  }
  OfflineArgs opt = a.common;
  // The recording must be in the units the calibration was made from.
  if (opt.units == "auto" && !loaded->units.empty()) opt.units = loaded->units;
  if (!loaded->units.empty() && opt.units != loaded->units) {
    print_check_error({ErrorCode::kInvalidArgument,
                       fmt::format("--units {} but the calibration was made from {}", opt.units, loaded->units)});
    return 1;
  }
  const bool g_given = opt.g_mps2 > 0.0 || std::isfinite(opt.latitude_deg);
  auto in = prepare_input(opt);
  if (!in) {
    print_check_error(in.error());
    return 1;
  }
  // The calibration outputs m/s² against the g it was made for, unless the user says otherwise.
  const double g = g_given ? in->options.g_mps2 : loaded->cal.g_mps2;
  const std::string g_source = g_given ? in->options.g_source : "calibration";
  auto v = solver::verify_calibration(loaded->cal, in->poses, g, opt.tolerance_mg);
  if (!v) {
    print_check_error(v.error());
    return 1;
  }
  for (auto& r : solver::saturation_reasons(in->detection)) v->reasons.push_back(std::move(r));
  v->accepted = v->reasons.empty();
  if (opt.format == "json") {
    nlohmann::json poses = nlohmann::json::array();
    for (std::size_t i = 0; i < in->poses.size(); ++i)
      poses.push_back({{"t_start_s", in->poses[i].t_start_s},
                       {"t_end_s", in->poses[i].t_end_s},
                       {"n", in->poses[i].n},
                       {"error_mg", v->error_mg[i]}});
    nlohmann::json reasons = nlohmann::json::array();
    for (const auto& r : v->reasons) reasons.push_back({{"code", r.code}, {"detail", r.detail}});
    const nlohmann::json j = {{"input", opt.file},
                              {"calibration", a.calibration},
                              {"model", solver::model_name(loaded->cal.model)},
                              {"units", in->units},
                              {"g_mps2", g},
                              {"g_source", g_source},
                              {"tolerance_mg", opt.tolerance_mg},
                              {"rms_mg", v->rms_mg},
                              {"max_abs_mg", v->max_abs_mg},
                              {"allowed_mg", v->allowed_mg},
                              {"accepted", v->accepted},
                              {"reasons", reasons},
                              {"poses", poses},
                              {"detection", detection_json(*in)}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::string s = format_input_text(*in);
    s += fmt::format("calibration {} (model {}), g = {:.6f} m/s² ({}), tolerance {:.3g} mg per pose\n", a.calibration,
                     solver::model_name(loaded->cal.model), g, g_source, opt.tolerance_mg);
    s += fmt::format("{:>4} {:>9} {:>9} {:>6} {:>12}\n", "pose", "t0 s", "t1 s", "n", "|a|-g mg");
    for (std::size_t i = 0; i < in->poses.size(); ++i)
      s += fmt::format("{:>4} {:>9.2f} {:>9.2f} {:>6} {:>12.3f}\n", i, in->poses[i].t_start_s, in->poses[i].t_end_s,
                       in->poses[i].n, v->error_mg[i]);
    s += fmt::format("RMS {:.3g} mg, largest {:.3g} mg, allowed {:.3g} mg ({} saturated interval(s) dropped)\n",
                     v->rms_mg, v->max_abs_mg, v->allowed_mg, in->detection.saturated_intervals);
    s += fmt::format("verdict: {}\n", v->accepted ? "ACCEPTED" : "REJECTED");
    for (const auto& x : v->reasons) s += fmt::format("  reason {}: {}\n", x.code, x.detail);
    std::printf("%s", s.c_str());
  }
  return v->accepted ? 0 : 1;
}

}  // namespace

void add_offline_check_command(CLI::App& app, int& exit_code) {
  auto args = std::make_shared<CheckArgs>();
  CLI::App* check =
      app.add_subcommand("check", "apply an existing calibration (solve JSON) to a recording of the same sensor");
  add_offline_options(*check, args->common);
  check->add_option("--calibration", args->calibration, "calibration in the calibctl solve JSON shape")->required();
  check->callback([args, &exit_code] { exit_code = run_check(*args); });
}

}  // namespace calib::calibctl
