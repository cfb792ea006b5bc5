// SPDX-License-Identifier: MIT
// The board's own fit: what goes on a device that holds a poorer model than the session's.
//
// Problem: a MAVLink board stores offsets and per-axis scales only (m6). The diagonal of an
// m9 fit is not the best m6 for that board: with misalignment the m9 diagonal absorbs none of
// it. So when StoragePlan::board_model names a model poorer than the session's, the session
// also fits that model on the same pose windows (the solver, not a copy of it), writes its
// parameters to the board and keeps the whole session fit host-side (host_calibration.hpp:
// the remainder against the board's read-back, so board ∘ host = the session's fit). What the
// host-side part is worth is the solver's own figure, the predicted worst-direction 1σ error
// of the calibrated output (CalibrationResult::predicted_error_mg, which with the REML error
// floor includes what the poorer model cannot explain): with the board's fit alone and with
// the host-side remainder applied (= the session's fit). Pure functions.
#pragma once

#include <nlohmann/json.hpp>
#include <optional>
#include <string>

#include "calib/drivers/calibration.hpp"
#include "calib/result.hpp"
#include "calib/solver/types.hpp"

namespace calib::flash {

struct BoardFitReport {
  std::string model;                         // the model fitted for the board ("m6")
  double board_only_predicted_error_mg = 0;  // the board fit's predicted error: the board's output alone
  double with_host_predicted_error_mg = 0;   // the session fit's: the board's output with the host part
  double board_only_rms_residual_mps2 = 0;   // RMS(‖a‖ − g) over the poses, board fit
  double with_host_rms_residual_mps2 = 0;    // the same, session fit
  bool operator==(const BoardFitReport&) const = default;
};

// The model to fit for the board, when the plan names one (StoragePlan::board_model) that is
// not the session's own; none otherwise (the board takes the plan's part of the fit).
std::optional<solver::Model> board_fit_model(const drivers::StoragePlan& plan, const solver::CalibrationResult& fit);

// The session's solve options for the board's model: no temperature terms, no model advice
// and no leave-one-pose-out refits (only the parameters and their predicted error are used);
// the session's method when it can solve that model, autocal otherwise.
solver::SolveOptions board_fit_options(solver::SolveOptions session, solver::Model model);

BoardFitReport board_fit_report(const solver::CalibrationResult& board, const solver::CalibrationResult& session_fit);

// {model, board_only_predicted_error_mg, with_host_predicted_error_mg,
//  board_only_rms_residual_mps2, with_host_rms_residual_mps2}
nlohmann::json board_fit_json(const BoardFitReport& r);
Result<BoardFitReport> board_fit_from_json(const nlohmann::json& j);

}  // namespace calib::flash
