// SPDX-License-Identifier: MIT
// mock_device entry point: parse the options, run the simulation (see mock_app.hpp).
#include <exception>
#include <iostream>

#include "mock_app.hpp"
#include "options.hpp"

int main(int argc, char** argv) {
  try {
    int status = 0;
    auto options = calib::mock::parse_options(argc, argv, status);
    if (!options) return status;
    return calib::mock::run_mock(*options);
  } catch (const std::exception& e) {
    std::cerr << "mock_device: fatal: " << e.what() << "\n";
    return 1;
  }
}
