// SPDX-License-Identifier: MIT
// The full pipeline (raw samples with motion between the poses → static detector → solve) stays
// near the Cramér–Rao bound: a few dozen runs with a fixed seed of what bench_pipeline_efficiency
// measures over 100 (1.033 against the bound with every still sample). The bound 1.15 is loose
// for 40 runs (the pooled figure's sampling spread is ≈ 4 %) but fails when the detector lets
// motion in (bias), drops still samples (the trims growing) or the fit's weights break.
#include <gtest/gtest.h>

#include "calib/solver_sim/pipeline_efficiency.hpp"

namespace calib::solver_sim {
namespace {

TEST(Pipeline, StreamedRecordingIsSolvedNearTheBound) {
  PipelineConfig c;
  c.runs = 40;
  c.seed = 7;
  const PipelineStats st = run_pipeline_efficiency(c);
  EXPECT_EQ(st.failures, 0);
  EXPECT_EQ(st.ok, c.runs);
  EXPECT_LT(st.pooled_detected, 1.15);
  EXPECT_LT(st.pooled_all_still, 1.15);
  EXPECT_GT(st.pooled_detected, 0.85);  // an estimator far below the bound is a broken bound
  EXPECT_GT(st.kept_fraction, 0.9);     // the trims keep ≥ 90 % of every still phase
}

}  // namespace
}  // namespace calib::solver_sim
