// SPDX-License-Identifier: MIT
// calibctl: the operator and scripting client of calibd, plus offline solver tools.
#include <cstdio>
#include <exception>

#include "commands.hpp"
#include "daemon_common.hpp"

int main(int argc, char** argv) {
  CLI::App app{"calibctl: calibrate MEMS accelerometers with calibd, or offline from recordings"};
  app.require_subcommand(1);
  int exit_code = 0;
  calib::calibctl::add_offline_commands(app, exit_code);
  calib::calibctl::add_daemon_commands(app, exit_code);
  calib::calibctl::add_report_commands(app, exit_code);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // CLI11 prints the message (or the help); its own codes (105, 106, 109, ...) become the
    // documented usage status.
    const int cli_code = app.exit(e);
    return cli_code == 0 ? 0 : calib::calibctl::kExitUsage;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "calibctl: %s\n", e.what());
    return 1;
  }
  return exit_code;
}
