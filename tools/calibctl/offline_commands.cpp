// SPDX-License-Identifier: MIT
// Offline commands, no daemon needed:
//   calibctl solve FILE.csv    one model × method → JSON (docs/solver-json.md) or a text table
//   calibctl compare FILE.csv  every valid model × method on the same poses (paper-style table)
//   calibctl check --calibration CAL.json FILE.csv  an existing calibration against a recording
// Exit status: 0 solved and accepted (compare: ran), 1 error or rejected, 2 usage.
#include <fmt/format.h>

#include <chrono>
#include <cstdio>
#include <memory>

#include "calib/solver/result_json.hpp"
#include "commands.hpp"
#include "offline_common.hpp"

namespace calib::calibctl {
namespace {

struct SolveArgs {
  OfflineArgs common;
  std::string model = "m9";
  std::string method = "autocal";
};

void print_error(const Error& e) {
  std::fprintf(stderr, "calibctl: %s: %s\n", std::string(error_code_name(e.code)).c_str(), e.message.c_str());
}

int run_solve(const SolveArgs& a) {
  const auto wall0 = std::chrono::steady_clock::now();
  auto model = solver::parse_model(a.model);
  auto method = solver::parse_method(a.method);
  if (!model || !method) {
    print_error(!model ? model.error() : method.error());
    return 2;
  }
  auto in = prepare_input(a.common);
  if (!in) {
    print_error(in.error());
    return 1;
  }
  solver::SolveOptions opt = in->options;
  opt.model = *model;
  opt.method = *method;
  auto r = solver::solve(in->poses, opt);
  if (!r) {
    print_error(r.error());
    return 1;
  }
  add_detection_reasons(*r, *in);
  const double wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  if (a.common.format == "json") {
    nlohmann::json j = solver::result_to_json(*r);
    j["units"] = in->units;
    j["input"] = a.common.file;
    j["detection"] = detection_json(*in);
    j["detection"]["total_s"] = wall_s;
    for (std::size_t i = 0; i < in->poses.size() && i < j["poses"].size(); ++i) {
      j["poses"][i]["t_start_s"] = in->poses[i].t_start_s;
      j["poses"][i]["t_end_s"] = in->poses[i].t_end_s;
    }
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", format_result_text(*r, *in).c_str());
    std::printf("time: read %.3f s, detect %.3f s, solve %.4f s, total %.3f s\n", in->read_s, in->detect_s,
                r->solve_time_s, wall_s);
  }
  return r->accepted ? 0 : 1;
}

struct MethodInfo {
  solver::Method method;
  const char* orientation;
  const char* equipment;
};

constexpr MethodInfo kMethodInfo[] = {
    {solver::Method::kSixPosition, "+-g on each axis (6 canonical poses)", "fixture with orthogonal faces"},
    {solver::Method::kKnown, ">=4 known non-coplanar orientations", "precision fixture or rig"},
    {solver::Method::kEllipsoid, "none", "none (hand-held still poses)"},
    {solver::Method::kAutocal, "none", "none (hand-held still poses)"},
    {solver::Method::kMle, "none", "none (hand-held still poses)"},
};

int run_compare(const OfflineArgs& a) {
  auto in = prepare_input(a);
  if (!in) {
    print_error(in.error());
    return 1;
  }
  nlohmann::json rows = nlohmann::json::array();
  std::string text = format_input_text(*in);
  text += fmt::format("{} still poses, g = {:.6f} m/s² ({}), tolerance {:.3g} mg\n", in->poses.size(),
                      in->options.g_mps2, in->options.g_source, in->options.tolerance_mg);
  text += fmt::format("{:<5} {:<13} {:<9} {:>10} {:>10} {:>8} {:>8} {:>9} {:>10} {:>7}  {:<38} {}\n", "model", "method",
                      "verdict", "rms m/s2", "lopo m/s2", "floor mg", "pred mg", "scale 1s", "bias 1s", "time ms",
                      "orientation knowledge", "equipment");
  for (solver::Model model :
       {solver::Model::kM6, solver::Model::kM9, solver::Model::kM12, solver::Model::kM9q, solver::Model::kM12q}) {
    for (const MethodInfo& mi : kMethodInfo) {
      if (!solver::pair_is_valid(model, mi.method, a.temperature)) continue;
      solver::SolveOptions opt = in->options;
      opt.model = model;
      opt.method = mi.method;
      auto r = solver::solve(in->poses, opt);
      if (r) add_detection_reasons(*r, *in);
      nlohmann::json row = {{"model", solver::model_name(model)},
                            {"method", solver::method_name(mi.method)},
                            {"orientation_knowledge", mi.orientation},
                            {"equipment", mi.equipment}};
      if (!r) {
        row["error"] = {{"code", error_code_name(r.error().code)}, {"message", r.error().message}};
        text += fmt::format("{:<5} {:<13} {:<9} {}\n", solver::model_name(model), solver::method_name(mi.method),
                            "error", r.error().message);
        rows.push_back(row);
        continue;
      }
      // Relative 1σ of the scale factors (mean over axes) and mean 1σ of the bias.
      double scale_rel = 0.0;
      for (int j = 0; j < 3; ++j) scale_rel += r->matrix_std(j, j) / std::abs(r->matrix(j, j)) / 3.0;
      const double bias_sd = r->bias_std.mean();
      row["accepted"] = r->accepted;
      row["rms_norm_error_after"] = r->rms_norm_error_after;
      row["lopo_rms_mps2"] = std::isfinite(r->lopo_rms_mps2) ? nlohmann::json(r->lopo_rms_mps2) : nlohmann::json();
      row["scale_rel_std"] = scale_rel;
      row["bias_std_mean"] = bias_sd;
      row["solve_time_s"] = r->solve_time_s;
      const nlohmann::json rj = solver::result_to_json(*r);
      row["reasons"] = rj["reasons"];
      row["warnings"] = rj["warnings"];
      row["error_floor_mg"] = rj["error_floor_mg"];
      row["predicted_error_mg"] = rj["predicted_error_mg"];
      row["scale_factors"] = rj["scale_factors"];
      row["scale_factors_std"] = rj["scale_factors_std"];
      row["misalignment_deg"] = rj["misalignment_deg"];
      row["misalignment_deg_std"] = rj["misalignment_deg_std"];
      rows.push_back(row);
      text += fmt::format(
          "{:<5} {:<13} {:<9} {:>10.3e} {:>10.3e} {:>8.3g} {:>8.3g} {:>9.2e} {:>10.3g} {:>7.2f}  {:<38} {}\n",
          solver::model_name(model), solver::method_name(mi.method), r->accepted ? "accepted" : "rejected",
          r->rms_norm_error_after, r->lopo_rms_mps2, r->error_floor_mg, r->predicted_error_mg, scale_rel, bias_sd,
          1e3 * r->solve_time_s, mi.orientation, mi.equipment);
      text += "      scale factors";
      for (int j = 0; j < 3; ++j) text += fmt::format(" {:.6g}±{:.2g}", r->scale_factors(j), r->scale_factors_std(j));
      text += "  non-orthogonality xy xz yz deg";
      for (int j = 0; j < 3; ++j)
        text += fmt::format(" {:.3f}±{:.3f}", r->misalignment_deg(j), r->misalignment_deg_std(j));
      text += "\n";
      for (const auto& x : r->reasons) text += fmt::format("      reason {}: {}\n", x.code, x.detail);
      for (const auto& x : r->warnings) text += fmt::format("      warning {}: {}\n", x.code, x.detail);
    }
  }
  if (a.format == "json") {
    nlohmann::json j = {{"input", a.file},
                        {"units", in->units},
                        {"g_mps2", in->options.g_mps2},
                        {"g_source", in->options.g_source},
                        {"detection", detection_json(*in)},
                        {"results", rows}};
    std::printf("%s\n", j.dump(2).c_str());
  } else {
    std::printf("%s", text.c_str());
  }
  return 0;
}

}  // namespace

void add_offline_commands(CLI::App& app, int& exit_code) {
  auto solve_args = std::make_shared<SolveArgs>();
  CLI::App* solve = app.add_subcommand("solve", "calibrate from a recording (CSV), no daemon needed");
  add_offline_options(*solve, solve_args->common);
  solve->add_option("--model", solve_args->model, "m6, m9, m12, m9q, m12q");
  solve->add_option("--method", solve_args->method, "six-position, known, ellipsoid, autocal, mle");
  solve->callback([solve_args, &exit_code] { exit_code = run_solve(*solve_args); });

  auto compare_args = std::make_shared<OfflineArgs>();
  CLI::App* compare = app.add_subcommand("compare", "run every valid model x method on a recording");
  add_offline_options(*compare, *compare_args);
  compare->callback([compare_args, &exit_code] { exit_code = run_compare(*compare_args); });

  add_offline_check_command(app, exit_code);
}

}  // namespace calib::calibctl
