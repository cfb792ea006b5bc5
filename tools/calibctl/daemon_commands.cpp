// Daemon commands (devices, calibrate, ...): owned by the control-plane work.
#include "commands.hpp"

namespace calib::calibctl {
void add_daemon_commands(CLI::App& /*app*/, int& /*exit_code*/) {}
}  // namespace calib::calibctl
