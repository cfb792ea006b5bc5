// SPDX-License-Identifier: MIT
// `calibctl resolve SESSION --model M --method X`: re-fits a stored session offline with the
// solver. The input is the session's Export document: each done pose's window of the device
// (mean, per-sample covariance, n, temperature, times; the plan's gravity direction as the
// known orientation). Pure apart from the solve itself.
#pragma once

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/solve.hpp"

namespace calib::calibctl {

struct ResolveInput {
  std::string serial;  // the device whose windows are used
  std::vector<solver::PoseWindow> poses;
  solver::SolveOptions options;  // g, its source, tolerance, robust and nominal as the session had them
};

// device: id or serial of a device of the session; empty: its first device. model "m9",
// "m9+t", ...; empty model / method: the session's. Errors: kInvalidArgument (unknown model or
// method, a pair the solver cannot solve), kNotFound (not a device of the session, or it has no
// done pose window).
Result<ResolveInput> resolve_input(const nlohmann::json& export_doc, const std::string& device,
                                   const std::string& model, const std::string& method);

// The solve JSON of docs/solver-json.md, with `session`, `device` and `input` ("session:ID")
// added the way `calibctl solve` adds `input`.
nlohmann::json resolve_json(const solver::CalibrationResult& r, const ResolveInput& in, const std::string& session);

}  // namespace calib::calibctl
