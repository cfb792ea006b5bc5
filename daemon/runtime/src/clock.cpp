// SPDX-License-Identifier: MIT
// The wall and monotonic clocks (see clock.hpp).
#include "calib/runtime/clock.hpp"

#include <chrono>

namespace calib::runtime {

double wall_s() {
  using namespace std::chrono;
  return duration<double>(system_clock::now().time_since_epoch()).count();
}

double mono_s() {
  using namespace std::chrono;
  return duration<double>(steady_clock::now().time_since_epoch()).count();
}

}  // namespace calib::runtime
