// SPDX-License-Identifier: MIT
// io.calibd.Export: a stored session as one document and its text forms. Pure: the caller
// reads the store; nothing here does I/O.
//   json: the document, indented;
//   yaml: the same document without its progress events (yaml-cpp, block style, strings
//         double-quoted; `progress_events_omitted` says how many were left out);
//   csv: one row per device and pose window, the raw material of the solve, each row followed by
//        that device's fitted parameters (model, method, verdict, K and b with their 1σ);
//   kalibr: each device's result in the scale-misalignment form of Kalibr's imu.yaml
//        (export_kalibr.cpp; the mapping is in docs/calibctl.md "Kalibr").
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
  // serial → the device's nominal sensitivity, input units per g, for the devices the daemon
  // knows now (the Kalibr form converts input units to m/s² with it).
  std::map<std::string, double> units_per_g;
};

nlohmann::json export_document(const ExportInput& in);

// The formats render_export knows.
inline constexpr const char* kExportFormats[] = {"json", "yaml", "csv", "kalibr"};
bool is_export_format(const std::string& format);

// format: one of kExportFormats; kInvalidArgument for anything else.
Result<std::string> render_export(const nlohmann::json& document, const std::string& format);

// The Kalibr form alone (export_kalibr.cpp): one `imuN` entry per device in slot order.
std::string render_kalibr(const nlohmann::json& document);

// Export format "samples": the stored raw samples of the session's pose windows as CSV,
// session,serial,pose,t_us,x,y,z,temp_c (input units; not part of the document: up to
// session::kMaxRawSamplesPerPose rows per pose and device). samples: serial → pose → rows as
// Store::pose_samples returns them.
inline constexpr const char* kSamplesFormat = "samples";
std::string render_samples_csv(const std::string& session,
                               const std::map<std::string, std::map<int, nlohmann::json>>& samples);

}  // namespace calib::service
