// SPDX-License-Identifier: MIT
// Writes JSON files atomically (temporary file + rename), so a reader polling the file
// (a test walking --power-cut-at-op, a script reading --truth-out) never sees half of one.
#pragma once

#include <filesystem>
#include <nlohmann/json.hpp>

namespace calib::mock {

bool write_json_atomically(const std::filesystem::path& path, const nlohmann::json& j);

}  // namespace calib::mock
