// SPDX-License-Identifier: MIT
// Entry point of the solver: pose windows in, a calibration result value out (no I/O).
//
// Fits a = K(T)·(ũ + q∘ũ²), ũ = u − b(T) (see model.hpp) with the requested method, then
// attaches covariance, Cramér–Rao bound, conditioning, leave-one-pose-out error and an
// acceptance verdict. Invalid input (non-finite values, too few or badly spread poses, an
// invalid model/method pair) is an Error, never an abort: inputs are checked before Ceres
// sees them.
#pragma once

#include <span>

#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver {

Result<CalibrationResult> solve(std::span<const PoseWindow> poses, const SolveOptions& opt);

// Whether `method` can solve `model` (m12 needs known orientations, ellipsoid only m6/m9, ...).
bool pair_is_valid(Model model, Method method, bool temperature) noexcept;

}  // namespace calib::solver
