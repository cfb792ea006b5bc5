// Offline commands (solve, compare): owned by the solver work; registered in main.cpp.
#include "commands.hpp"

namespace calib::calibctl {
void add_offline_commands(CLI::App& /*app*/, int& /*exit_code*/) {}
}  // namespace calib::calibctl
