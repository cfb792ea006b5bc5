// SPDX-License-Identifier: MIT
// JSON form of a CalibrationResult: the output of `calibctl solve --format json`, embedded by
// the daemon in its results and read back by `calibctl write --from FILE.json`.
// Field names and shapes are documented in docs/solver-json.md and are stable.
#pragma once

#include <nlohmann/json.hpp>

#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver {

nlohmann::json result_to_json(const CalibrationResult& r);
// Accepts what result_to_json writes (unknown fields ignored); checks shapes and finiteness.
Result<CalibrationResult> result_from_json(const nlohmann::json& j);

}  // namespace calib::solver
