// SPDX-License-Identifier: MIT
// The board's own fit (see board_fit.hpp).
#include "calib/flash/board_fit.hpp"

#include "calib/solver/solve.hpp"

namespace calib::flash {

std::optional<solver::Model> board_fit_model(const drivers::StoragePlan& plan, const solver::CalibrationResult& fit) {
  if (plan.complete || plan.board_model.empty()) return std::nullopt;
  auto model = solver::parse_model(plan.board_model);
  if (!model) return std::nullopt;
  if (*model == fit.model && !fit.has_temperature) return std::nullopt;  // the session fit already is the board's
  return *model;
}

solver::SolveOptions board_fit_options(solver::SolveOptions session, solver::Model model) {
  session.model = model;
  session.temperature_terms = false;
  session.advise_models = false;
  session.compute_lopo = false;
  if (!solver::pair_is_valid(model, session.method, false)) session.method = solver::Method::kAutocal;
  return session;
}

BoardFitReport board_fit_report(const solver::CalibrationResult& board, const solver::CalibrationResult& session_fit) {
  return BoardFitReport{std::string(solver::model_name(board.model)), board.predicted_error_mg,
                        session_fit.predicted_error_mg, board.rms_norm_error_after, session_fit.rms_norm_error_after};
}

nlohmann::json board_fit_json(const BoardFitReport& r) {
  return {{"model", r.model},
          {"board_only_predicted_error_mg", r.board_only_predicted_error_mg},
          {"with_host_predicted_error_mg", r.with_host_predicted_error_mg},
          {"board_only_rms_residual_mps2", r.board_only_rms_residual_mps2},
          {"with_host_rms_residual_mps2", r.with_host_rms_residual_mps2}};
}

Result<BoardFitReport> board_fit_from_json(const nlohmann::json& j) {
  constexpr const char* kNumbers[] = {"board_only_predicted_error_mg", "with_host_predicted_error_mg",
                                      "board_only_rms_residual_mps2", "with_host_rms_residual_mps2"};
  bool ok = j.is_object() && j.value("model", nlohmann::json()).is_string();
  for (const char* k : kNumbers) ok = ok && j.value(k, nlohmann::json()).is_number();
  if (!ok) return fail(ErrorCode::kCorrupt, "board fit: unreadable record");
  return BoardFitReport{j["model"].get<std::string>(), j[kNumbers[0]].get<double>(), j[kNumbers[1]].get<double>(),
                        j[kNumbers[2]].get<double>(), j[kNumbers[3]].get<double>()};
}

}  // namespace calib::flash
