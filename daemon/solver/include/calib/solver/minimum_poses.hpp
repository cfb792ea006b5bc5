// SPDX-License-Identifier: MIT
// The fewest poses solve() accepts for a model and method (its kInsufficientData rule), so a
// caller can refuse a plan before collecting it (StartSession).
#pragma once

#include "calib/solver/types.hpp"

namespace calib::solver {

int minimum_poses(Model model, Method method, bool temperature);

}  // namespace calib::solver
