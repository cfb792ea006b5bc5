// SPDX-License-Identifier: MIT
// io.calibd.Export: a stored session as one document and its text forms. Pure: the caller
// reads the store; nothing here does I/O.
//   json: the document, indented;  yaml: the same document (yaml-cpp, block style, strings
//   double-quoted);  csv: one row per device and pose window, the raw material of the solve.
#pragma once

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/types.hpp"
#include "calib/store/store.hpp"

namespace calib::service {

struct ExportInput {
  store::SessionRow session;
  std::map<std::string, std::map<int, solver::PoseWindow>> windows;  // serial → pose → window
  std::map<int, std::string> pose_status;                            // pose → "done"/"skipped"/...
  std::vector<nlohmann::json> results;
  std::vector<nlohmann::json> events;
};

nlohmann::json export_document(const ExportInput& in);

// format: "json", "yaml" or "csv"; kInvalidArgument for anything else.
Result<std::string> render_export(const nlohmann::json& document, const std::string& format);

}  // namespace calib::service
