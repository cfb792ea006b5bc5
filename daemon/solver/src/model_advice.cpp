// SPDX-License-Identifier: MIT
// Which richer model would lower the error floor: when the residuals exceed the white noise,
// the same poses are refitted with each richer model the method can solve (m6 → m9, m9 → m9q,
// m12 → m12q, known orientations also → m12; +t when every pose has a temperature spanning
// ≥ 2 °C) and compared by their leave-one-pose-out prediction error (in-sample RMS always
// favours more parameters; LOPO does not). The best one is named in the warning richer_model
// when it lowers the LOPO error by at least 10 % and is itself accepted; otherwise the warning
// lists what was tried (and why a better-predicting model was rejected).
#include <fmt/format.h>

#include <cmath>

#include "calib/solver/solve.hpp"
#include "steps.hpp"

namespace calib::solver::detail {
namespace {

struct Candidate {
  Model model;
  bool temperature;
};

std::vector<Candidate> richer(Model m, bool temperature, bool known, bool temps_available) {
  std::vector<Candidate> c;
  switch (m) {
    case Model::kM6:
      c.push_back({Model::kM9, temperature});
      if (known) c.push_back({Model::kM12, temperature});
      break;
    case Model::kM9:
      c.push_back({Model::kM9q, temperature});
      if (known) c.push_back({Model::kM12, temperature});
      break;
    case Model::kM12:
      c.push_back({Model::kM12q, temperature});
      break;
    case Model::kM9q:
      if (known) c.push_back({Model::kM12q, temperature});
      break;
    case Model::kM12q:
      break;
  }
  if (!temperature && temps_available) c.push_back({m, true});
  return c;
}

bool temperatures_span(std::span<const PoseWindow> poses) {
  double lo = 1e300, hi = -1e300;
  for (const auto& p : poses) {
    if (!std::isfinite(p.temp_c)) return false;
    lo = std::min(lo, p.temp_c);
    hi = std::max(hi, p.temp_c);
  }
  return hi - lo >= 2.0;
}

std::string label(Model m, bool t) {
  return std::string(model_name(m)) + (t ? "+t" : "");
}

}  // namespace

void attach_model_advice(std::span<const PoseWindow> poses, const SolveOptions& opt, CalibrationResult& r) {
  if (!std::isfinite(r.lopo_rms_mps2)) return;
  const bool known = opt.method == Method::kKnown || opt.method == Method::kSixPosition;
  std::string best;
  double best_lopo = r.lopo_rms_mps2;
  double best_floor = r.error_floor_mg;
  std::string tried;
  for (const Candidate& c : richer(opt.model, opt.temperature_terms, known, temperatures_span(poses))) {
    Method method = opt.method;
    if (!pair_is_valid(c.model, method, c.temperature)) method = known ? Method::kKnown : Method::kAutocal;
    if (!pair_is_valid(c.model, method, c.temperature)) continue;
    SolveOptions o = opt;
    o.model = c.model;
    o.method = method;
    o.temperature_terms = c.temperature;
    o.advise_models = false;
    auto rc = solve(poses, o);
    if (!rc || !std::isfinite(rc->lopo_rms_mps2)) continue;
    tried += fmt::format("{}{} {:.3g} mg{}", tried.empty() ? "" : ", ", label(c.model, c.temperature),
                         rc->lopo_rms_mps2 / kMgMps2,
                         rc->accepted || rc->reasons.empty() ? "" : " but rejected: " + rc->reasons.front().code);
    if (rc->accepted && rc->lopo_rms_mps2 < best_lopo) {  // never send the operator to a rejected model
      best_lopo = rc->lopo_rms_mps2;
      best_floor = rc->error_floor_mg;
      best = label(c.model, c.temperature);
    }
  }
  if (tried.empty()) return;
  const std::string self = label(opt.model, opt.temperature_terms);
  if (!best.empty() && best_lopo < 0.9 * r.lopo_rms_mps2) {
    r.suggested_model = best;
    r.warnings.push_back(
        {"richer_model",
         fmt::format("{} lowers the leave-one-pose-out error from {:.3g} to {:.3g} mg and the floor "
                     "from {:.3g} to {:.3g} mg (tried: {}): solve with --model {}",
                     best, r.lopo_rms_mps2 / kMgMps2, best_lopo / kMgMps2, r.error_floor_mg, best_floor, tried, best)});
  } else {
    r.warnings.push_back(
        {"richer_model", fmt::format("no accepted richer model predicts left-out poses better than {} ({:.3g} mg; "
                                     "tried: {}): the floor is per-pose error (drift, nonlinearity, fixture or "
                                     "hand) or the poses cannot determine the richer model",
                                     self, r.lopo_rms_mps2 / kMgMps2, tried)});
  }
}

void attach_simpler_model(std::span<const PoseWindow> poses, const SolveOptions& opt, CalibrationResult& r) {
  if (opt.model == Model::kM6 || undetermined_misalignment(r, opt.tolerance_mg) < 0) return;
  Reason* why = nullptr;
  for (auto& x : r.reasons)
    if (x.code == "predicted_error_high") why = &x;
  if (why == nullptr || !pair_is_valid(Model::kM6, opt.method, opt.temperature_terms)) return;
  SolveOptions o = opt;
  o.model = Model::kM6;
  o.advise_models = false;
  o.compute_lopo = false;
  auto r6 = solve(poses, o);
  if (!r6) return;
  why->detail += r6->accepted
                     ? fmt::format(". m6 on these poses is accepted (predicted error {:.3g} mg, floor {:.3g} mg)",
                                   r6->predicted_error_mg, r6->error_floor_mg)
                     : fmt::format(". m6 on these poses is rejected too ({})",
                                   r6->reasons.empty() ? "" : r6->reasons.front().code);
}

}  // namespace calib::solver::detail
