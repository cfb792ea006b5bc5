// SPDX-License-Identifier: MIT
// Static-interval detection on a recording: finds the still poses and their statistics.
//
// Problem: a recording mixes still poses with hand/rig motion; the solver needs the still
// parts only. Each sample gets the variance of a centred window (sum over the three axes).
// The threshold adapts to the sensor itself: its white-noise level is measured from first
// differences (var(Δu)/2 is barely touched by smooth motion), taken as a low quantile over
// the recording, and multiplied by `threshold_multiplier`. Runs of still samples longer than
// `min_still_s` become intervals, trimmed by `trim_s` at both ends.
// Failures survived: empty or non-finite input (error), sample gaps (no interval spans a gap
// larger than gap_factor × the typical spacing), saturated/pegged axes (interval dropped and
// counted), a recording that never stands still (no intervals → the caller gets an error),
// a logger faster than its sensor (rows repeating the previous one: when more than half the
// rows repeat, the repeats are collapsed so that every sample is a distinct sensor update, and
// the update rate and repeat factor are reported), bursty host time stamps (equal or jittered
// stamps: windows count samples, the typical spacing is the mean of the spacings clipped at 10 ×
// the median, so bursts neither open false gaps nor shrink the window), slow tilts inside a still
// run (an interval whose direction at its start and end differs by more than max_tilt_deg is
// split until each piece holds still), taps at the start or end of a pose (excluded by the
// centred window, which only calls a sample still when the whole window around it is quiet,
// and by trim_s).
#pragma once

#include <Eigen/Core>
#include <vector>

#include "calib/result.hpp"
#include "calib/solver/sample_array.hpp"
#include "calib/solver/types.hpp"

namespace calib::solver {

struct Recording {
  SampleArray<double> t_s;             // seconds, increasing
  SampleArray<Eigen::Vector3d> accel;  // input units
  SampleArray<double> temp_c;          // empty or one per sample
};

struct StaticDetectorOptions {
  double window_s = 1.0;              // variance window
  double threshold_multiplier = 6.0;  // × measured noise variance
  double noise_quantile = 0.25;       // low quantile of the difference-based noise estimate
  double min_still_s = 1.0;
  double trim_s = 0.3;
  double gap_factor = 5.0;       // a spacing above gap_factor × median is a gap
  double range_units = 0.0;      // |u| ≥ range_units·(1 − 1e-3) counts as saturated; 0 = unknown
  double max_tilt_deg = 2.0;     // direction change across one interval before it is split
  bool collapse_repeats = true;  // treat repeated rows as one sensor update (see above)
};

// A still interval the detector dropped because an axis was saturated or pegged.
struct SaturatedInterval {
  double t_start_s = 0.0;
  double t_end_s = 0.0;
  int axis = 0;  // 0, 1, 2 = x, y, z
};

struct DetectionReport {
  std::vector<PoseWindow> poses;
  double noise_variance = 0.0;  // measured per-axis white-noise variance (sum of axes)
  double threshold = 0.0;       // applied window-variance threshold
  double median_dt_s = 0.0;
  int gaps = 0;                 // sample gaps found
  int saturated_intervals = 0;  // dropped because an axis was saturated or pegged
  // Additions: timing and the logger's repeat pattern.
  double mean_dt_s = 0.0;                    // typical spacing of distinct samples (clipped mean)
  std::size_t rows = 0;                      // samples in the recording
  std::size_t distinct = 0;                  // samples used (repeats collapsed)
  double repeat_factor = 1.0;                // rows per distinct update (1: no repeats collapsed)
  double update_rate_hz = 0.0;               // 1 / mean_dt_s
  int tilted_intervals = 0;                  // intervals split because the direction drifted
  std::vector<SaturatedInterval> saturated;  // the saturated_intervals dropped, in time order
};

Result<DetectionReport> detect_static(const Recording& rec, const StaticDetectorOptions& opt);
// The verdict on what the detector dropped: one `pose_saturated` reason for every still interval
// dropped because an axis was saturated or pegged (a range too small for this sensor's 1 g, or a
// broken axis), so that a calibration from the remaining poses is not accepted as if nothing
// happened. Used by the offline commands (solve, compare, check).
std::vector<Reason> saturation_reasons(const DetectionReport& rep);
// Convenience: the windows only; an error when none is found.
Result<std::vector<PoseWindow>> detect_static_intervals(const Recording& rec, const StaticDetectorOptions& opt);

}  // namespace calib::solver
