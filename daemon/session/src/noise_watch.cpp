// SPDX-License-Identifier: MIT
// The noise watch (see noise_watch.hpp).
#include "calib/session/noise_watch.hpp"

#include <algorithm>
#include <vector>

namespace calib::session {
namespace {

double median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

}  // namespace

std::optional<NoiseFinding> NoiseWatch::refused(const signal::BlockStats& block) {
  if (block.n < 2) return std::nullopt;
  sigma_.push_back(block.stddev());
  mean_.push_back(block.mean());
  if (static_cast<int>(sigma_.size()) > config_.window_blocks) {
    sigma_.pop_front();
    mean_.pop_front();
  }
  if (static_cast<int>(sigma_.size()) < config_.window_blocks) return std::nullopt;
  NoiseFinding f;
  for (int a = 0; a < 3; ++a) {
    std::vector<double> s;
    double lo = mean_.front()[a];
    double hi = lo;
    for (std::size_t i = 0; i < sigma_.size(); ++i) {
      s.push_back(sigma_[i][a]);
      lo = std::min(lo, mean_[i][a]);
      hi = std::max(hi, mean_[i][a]);
    }
    f.noise_units[a] = median(std::move(s));
    if (hi - lo > config_.steady_k * f.noise_units[a]) return std::nullopt;  // the fixture moves
  }
  f.noise_units.maxCoeff(&f.axis);
  const double wanted = config_.k_sigma * f.noise_units[f.axis];
  sigma_.clear();
  mean_.clear();
  if (wanted <= config_.max_threshold_units) {
    f.kind = NoiseFinding::Kind::kAdapt;
    f.threshold_units = wanted;
    return f;
  }
  if (too_noisy_reported_) return std::nullopt;
  too_noisy_reported_ = true;
  f.kind = NoiseFinding::Kind::kTooNoisy;
  f.threshold_units = config_.max_threshold_units;
  return f;
}

void NoiseWatch::still() {
  sigma_.clear();
  mean_.clear();
  too_noisy_reported_ = false;
}

}  // namespace calib::session
