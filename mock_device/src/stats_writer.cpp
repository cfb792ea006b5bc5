// SPDX-License-Identifier: MIT
// Atomic JSON file writer (see stats_writer.hpp).
#include "stats_writer.hpp"

#include <unistd.h>

#include <fstream>
#include <string>

namespace calib::mock {

bool write_json_atomically(const std::filesystem::path& path, const nlohmann::json& j) {
  const std::filesystem::path tmp = path.string() + ".tmp" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::trunc);
    if (!out) return false;
    out << j.dump(2) << "\n";
    if (!out) return false;
  }
  std::error_code ec;
  std::filesystem::rename(tmp, path, ec);
  return !ec;
}

}  // namespace calib::mock
