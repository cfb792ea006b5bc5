// SPDX-License-Identifier: MIT
// Static-interval detection (see static_detector.hpp for the problem and failures survived).
// Per sample k, over a centred window of 2h+1 samples inside one gap-free segment:
//   v_k = Σ_axes var(u)            (motion + noise)
//   w_k = Σ_axes mean((Δu)²) / 2   (white noise; smooth motion barely contributes)
// noise = low quantile of w over the recording, threshold = multiplier · noise;
// still where v_k ≤ threshold. A run of still centres [k, e] is quiet over [k − h, e + h];
// that span, trimmed by trim_s at both ends, becomes an interval when ≥ min_still_s.
#include "calib/solver/static_detector.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>

namespace calib::solver {
namespace {

struct Segment {
  std::size_t begin;
  std::size_t end;  // exclusive
};

Result<void> check_recording(const Recording& rec) {
  if (rec.accel.empty()) return fail(ErrorCode::kInsufficientData, "the recording has no samples");
  if (rec.t_s.size() != rec.accel.size()) return fail(ErrorCode::kInvalidArgument, "time and sample counts differ");
  if (!rec.temp_c.empty() && rec.temp_c.size() != rec.accel.size())
    return fail(ErrorCode::kInvalidArgument, "temperature and sample counts differ");
  for (std::size_t i = 0; i < rec.accel.size(); ++i) {
    if (!rec.accel[i].allFinite() || !std::isfinite(rec.t_s[i]))
      return fail(ErrorCode::kInvalidArgument, fmt::format("sample {} is not finite", i));
    if (i > 0 && rec.t_s[i] < rec.t_s[i - 1])
      return fail(ErrorCode::kInvalidArgument, fmt::format("time goes backwards at sample {}", i));
  }
  return {};
}

// The q-quantile of v; reorders v.
double quantile_in_place(SampleArray<double>& v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::size_t>(std::clamp(q, 0.0, 1.0) * static_cast<double>(v.size() - 1));
  std::nth_element(v.begin(), v.begin() + static_cast<long>(k), v.end());
  return v[k];
}

// The first saturated or pegged axis of the interval [a, b), or -1. Pegged: at least half the
// interval's samples of an axis sit exactly at the recording's extreme on that axis while another
// axis moves — a clip (noise around a mean beyond the clip leaves a few samples below it, so the
// axis need not be frozen).
int saturated_axis(const Recording& rec, std::size_t a, std::size_t b, const StaticDetectorOptions& opt,
                   const Eigen::Vector3d& lo, const Eigen::Vector3d& hi) {
  bool moves[3] = {false, false, false};
  std::size_t at_extreme[3] = {0, 0, 0};
  for (std::size_t k = a; k < b; ++k)
    for (int j = 0; j < 3; ++j) {
      const double v = rec.accel[k](j);
      if (opt.range_units > 0.0 && std::abs(v) >= opt.range_units * (1.0 - 1e-3)) return j;
      moves[j] = moves[j] || v != rec.accel[a](j);
      at_extreme[j] += v == lo(j) || v == hi(j) ? 1 : 0;
    }
  for (int j = 0; j < 3; ++j)
    if (2 * at_extreme[j] >= b - a && (moves[(j + 1) % 3] || moves[(j + 2) % 3])) return j;
  return -1;
}

// Whether the rows look like a logger faster than its sensor: more than half the rows repeat the
// previous one exactly, or the most common run of identical rows is 2 or longer (a logger at 2×
// the sensor's rate repeats exactly half its rows; at 2.5× runs of 2 and 3 alternate). Repeats a
// quiet, coarsely quantised sensor produces on its own come in runs whose most common length is
// 1 (geometric), and are kept.
bool logger_repeats_rows(const Recording& rec) {
  constexpr std::size_t kLongest = 64;  // longer runs share the last bin
  std::array<std::size_t, kLongest + 1> runs{};
  std::size_t repeats = 0, run = 1;
  for (std::size_t i = 1; i <= rec.accel.size(); ++i) {
    if (i < rec.accel.size() && rec.accel[i] == rec.accel[i - 1]) {
      ++repeats;
      ++run;
      continue;
    }
    ++runs[std::min(run, kLongest)];
    run = 1;
  }
  if (2 * repeats > rec.accel.size()) return true;
  std::size_t mode = 1;
  for (std::size_t l = 2; l <= kLongest; ++l)
    if (runs[l] > runs[mode]) mode = l;
  return mode >= 2;
}

// Rows equal to the previous row on all three axes, collapsed to the first of each run.
Recording collapse_repeats(const Recording& rec) {
  Recording out;
  for (std::size_t i = 0; i < rec.accel.size(); ++i) {
    if (i > 0 && rec.accel[i] == rec.accel[i - 1]) continue;
    out.t_s.push_back(rec.t_s[i]);
    out.accel.push_back(rec.accel[i]);
    if (!rec.temp_c.empty()) out.temp_c.push_back(rec.temp_c[i]);
  }
  return out;
}

PoseWindow window_stats(const Recording& rec, std::size_t a, std::size_t b, const Eigen::Vector3d& ref) {
  PoseWindow w;
  w.n = static_cast<int>(b + 1 - a);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (std::size_t i = a; i <= b; ++i) sum += rec.accel[i] - ref;
  const Eigen::Vector3d mc = sum / w.n;
  Eigen::Matrix3d c = Eigen::Matrix3d::Zero();
  for (std::size_t i = a; i <= b; ++i) {
    const Eigen::Vector3d x = rec.accel[i] - ref - mc;
    c += x * x.transpose();
  }
  w.mean = mc + ref;
  w.cov = w.n > 1 ? Eigen::Matrix3d(c / (w.n - 1)) : Eigen::Matrix3d::Zero();
  w.t_start_s = rec.t_s[a];
  w.t_end_s = rec.t_s[b];
  w.temp_c = std::numeric_limits<double>::quiet_NaN();
  if (!rec.temp_c.empty()) {
    double t = 0.0;
    for (std::size_t i = a; i <= b; ++i) t += rec.temp_c[i];
    w.temp_c = t / w.n;
  }
  return w;
}

Eigen::Vector3d span_mean(const Recording& rec, std::size_t a, std::size_t b) {
  Eigen::Vector3d s = Eigen::Vector3d::Zero();
  for (std::size_t i = a; i < b; ++i) s += rec.accel[i] - rec.accel[a];
  return rec.accel[a] + s / static_cast<double>(b - a);
}

// [a, b] split in halves until the mean of its first and last fifth agree within the tilt
// limit (tilt_units) or significance (6σ of the difference), or halves would be shorter than min_s.
void split_tilted(const Recording& rec, std::size_t a, std::size_t b, double tilt_units, double noise_var, double min_s,
                  int depth, std::vector<std::pair<std::size_t, std::size_t>>& out) {
  if (rec.t_s[b] - rec.t_s[a] < min_s) return;
  const std::size_t edge = std::max<std::size_t>(3, (b + 1 - a) / 5);
  if (depth >= 4 || 2 * edge > b + 1 - a) {
    out.emplace_back(a, b);
    return;
  }
  const double d = (span_mean(rec, b + 1 - edge, b + 1) - span_mean(rec, a, a + edge)).norm();
  if (d <= tilt_units || d <= 6.0 * std::sqrt(2.0 * noise_var / static_cast<double>(edge))) {
    out.emplace_back(a, b);
    return;
  }
  const std::size_t mid = a + (b - a) / 2;
  if (rec.t_s[mid] - rec.t_s[a] < min_s || rec.t_s[b] - rec.t_s[mid + 1] < min_s) {
    out.emplace_back(a, b);  // halves would be too short: the shortest piece that still counts
    return;
  }
  split_tilted(rec, a, mid, tilt_units, noise_var, min_s, depth + 1, out);
  split_tilted(rec, mid + 1, b, tilt_units, noise_var, min_s, depth + 1, out);
}

}  // namespace

Result<DetectionReport> detect_static(const Recording& input, const StaticDetectorOptions& opt) {
  if (auto ok = check_recording(input); !ok) return std::unexpected(ok.error());
  if (!(opt.window_s > 0.0) || !(opt.threshold_multiplier > 0.0) || !(opt.min_still_s >= 0.0) || !(opt.trim_s >= 0.0) ||
      !(opt.gap_factor > 1.0))
    return fail(ErrorCode::kInvalidArgument, "static detector options out of range");
  DetectionReport rep;
  rep.rows = input.accel.size();
  Recording collapsed;
  const bool collapse = opt.collapse_repeats && logger_repeats_rows(input);
  if (collapse) collapsed = collapse_repeats(input);
  const Recording& rec = collapse ? collapsed : input;
  const std::size_t n = rec.accel.size();
  rep.distinct = n;
  rep.repeat_factor = static_cast<double>(rep.rows) / static_cast<double>(std::max<std::size_t>(n, 1));
  if (n < 3) return fail(ErrorCode::kInsufficientData, "the recording is too short");
  // The spacing before sample i, recomputed where needed: one scratch buffer serves the median
  // spacing and then the noise estimates. Every array of the recording's length is a fresh
  // allocation whose page faults, on a virtual machine, cost more than the arithmetic of the
  // whole detector: as few as possible, and SampleArrays (huge pages; docs/solver.md, "Speed").
  auto spacing = [&rec](std::size_t i) { return rec.t_s[i] - rec.t_s[i - 1]; };
  const auto spacings = static_cast<double>(n - 1);
  SampleArray<double> scratch;
  scratch.reserve(n - 1);
  for (std::size_t i = 1; i < n; ++i) scratch.push_back(spacing(i));
  rep.median_dt_s = quantile_in_place(scratch, 0.5);
  {
    // Typical spacing: mean with every spacing clipped at 10 × max(median, mean), so that gaps do
    // not count and bursty stamps (a tiny median, the mean carrying the true rate) do.
    double mean = 0.0;
    for (std::size_t i = 1; i < n; ++i) mean += spacing(i);
    mean /= spacings;
    const double clip = 10.0 * std::max(rep.median_dt_s, mean);
    double s = 0.0;
    for (std::size_t i = 1; i < n; ++i) s += std::min(spacing(i), clip);
    rep.mean_dt_s = s / spacings;
  }
  if (!(rep.mean_dt_s > 0.0)) return fail(ErrorCode::kInvalidArgument, "every sample has the same time stamp");
  rep.update_rate_hz = 1.0 / rep.mean_dt_s;
  const double gap_s = opt.gap_factor * rep.mean_dt_s;
  std::vector<Segment> segments;
  std::size_t seg_begin = 0;
  for (std::size_t i = 1; i < n; ++i) {
    if (spacing(i) > gap_s) {
      segments.push_back({seg_begin, i});
      seg_begin = i;
      ++rep.gaps;
    }
  }
  segments.push_back({seg_begin, n});
  const auto h = static_cast<std::size_t>(std::max(2.0, std::round(0.5 * opt.window_s / rep.mean_dt_s)));

  // Prefix sums of centred values, squares and squared differences, kept for the last 2h + 2
  // samples only (a window needs the sums at its two ends): the same sums in the same order as
  // whole prefix arrays, without three arrays of the recording's length.
  const Eigen::Vector3d ref = rec.accel[0];
  const std::size_t ring = 2 * h + 2;
  std::vector<Eigen::Vector3d> s1(ring), s2(ring);
  std::vector<double> sd(ring);
  s1[0].setZero();
  s2[0].setZero();
  sd[0] = 0.0;
  SampleArray<double> var(n, std::numeric_limits<double>::infinity());
  SampleArray<double>& noise = scratch;
  noise.clear();
  std::size_t seg = 0;  // segment of the window's first sample a
  for (std::size_t i = 0; i < n; ++i) {
    // Prefix sums up to i + 1 from those up to i.
    const Eigen::Vector3d x = rec.accel[i] - ref;
    const std::size_t cur = i % ring, next = (i + 1) % ring;
    s1[next] = s1[cur] + x;
    s2[next] = s2[cur] + x.cwiseProduct(x);
    sd[next] = sd[cur] + (i + 1 < n ? (rec.accel[i + 1] - rec.accel[i]).squaredNorm() : 0.0);
    // The window [a, b) = [k − h, k + h + 1] ending here, when it lies inside one segment.
    const std::size_t b = i + 1;
    if (b < 2 * h + 1) continue;
    const std::size_t a = b - (2 * h + 1), k = a + h;
    while (segments[seg].end <= a) ++seg;
    if (b > segments[seg].end) continue;
    const double m = static_cast<double>(b - a);
    const Eigen::Vector3d mean = (s1[b % ring] - s1[a % ring]) / m;
    var[k] = std::max(0.0, ((s2[b % ring] - s2[a % ring]) / m - mean.cwiseProduct(mean)).sum());
    noise.push_back((sd[(b - 1) % ring] - sd[a % ring]) / (m - 1.0) / 2.0);
  }
  rep.noise_variance = quantile_in_place(noise, opt.noise_quantile);
  const double floor = 1e-12 * (ref.squaredNorm() + 1e-300);
  rep.threshold = std::max(opt.threshold_multiplier * rep.noise_variance, floor);

  Eigen::Vector3d lo = rec.accel[0], hi = rec.accel[0];
  for (const auto& u : rec.accel) {
    lo = lo.cwiseMin(u);
    hi = hi.cwiseMax(u);
  }
  // Tilt limit in input units: max_tilt_deg of the gravity vector, whose size is half the widest
  // span an axis covers in a calibration recording.
  const double g_units = 0.5 * (hi - lo).maxCoeff();
  const double tilt_units = g_units * opt.max_tilt_deg * std::numbers::pi / 180.0;
  std::size_t k = 0;
  while (k < n) {
    if (!(var[k] <= rep.threshold)) {
      ++k;
      continue;
    }
    std::size_t e = k;
    while (e + 1 < n && var[e + 1] <= rep.threshold && spacing(e + 1) <= gap_s) ++e;
    // Centres [k, e] have quiet windows, so the quiet span is [k − h, e + h]; trim it by trim_s.
    const std::size_t first = k - h, last = e + h;
    std::size_t a = first, b = last;
    while (a < b && rec.t_s[a] < rec.t_s[first] + opt.trim_s) ++a;
    while (b > a && rec.t_s[b] > rec.t_s[last] - opt.trim_s) --b;
    k = e + 1;
    if (b <= a || rec.t_s[b] - rec.t_s[a] < opt.min_still_s) continue;
    if (const int axis = saturated_axis(rec, a, b + 1, opt, lo, hi); axis >= 0) {
      ++rep.saturated_intervals;
      rep.saturated.push_back({rec.t_s[a], rec.t_s[b], axis});
      continue;
    }
    std::vector<std::pair<std::size_t, std::size_t>> pieces;
    split_tilted(rec, a, b, tilt_units, rep.noise_variance, opt.min_still_s, 0, pieces);
    if (pieces.size() != 1 || pieces.front() != std::pair{a, b}) ++rep.tilted_intervals;
    for (auto [pa, pb] : pieces) rep.poses.push_back(window_stats(rec, pa, pb, ref));
  }
  return rep;
}

std::vector<Reason> saturation_reasons(const DetectionReport& rep) {
  std::vector<Reason> out;
  for (const SaturatedInterval& s : rep.saturated)
    out.push_back({"pose_saturated",
                   fmt::format("the still interval {:.2f}-{:.2f} s has axis {} saturated (at full scale or pinned at "
                               "the recording's extreme): that pose was left out and the calibration is not trusted; "
                               "use a larger range (or a smaller offset) and redo the pose",
                               s.t_start_s, s.t_end_s, "xyz"[s.axis])});
  return out;
}

Result<std::vector<PoseWindow>> detect_static_intervals(const Recording& rec, const StaticDetectorOptions& opt) {
  auto rep = detect_static(rec, opt);
  if (!rep) return std::unexpected(rep.error());
  if (rep->poses.empty())
    return fail(ErrorCode::kInsufficientData,
                fmt::format("no still interval of at least {} s found (the recording never stands still{})",
                            opt.min_still_s, rep->saturated_intervals > 0 ? ", or every still part is saturated" : ""));
  return std::move(rep->poses);
}

}  // namespace calib::solver
