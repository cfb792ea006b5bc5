// SPDX-License-Identifier: MIT
// Pose plans: sizes, unit directions, distinctness, labels, custom plans.
#include <gtest/gtest.h>

#include <cmath>
#include <nlohmann/json.hpp>
#include <set>

#include "calib/session/pose_plan.hpp"

using namespace calib::session;

TEST(PosePlan, BuiltinSizesAreDistinctUnitVectors) {
  for (int count : {6, 12, 18, 26}) {
    auto plan = builtin_plan(count);
    ASSERT_TRUE(plan) << count;
    EXPECT_EQ(plan->size(), static_cast<std::size_t>(count));
    std::set<std::string> labels;
    for (const auto& p : *plan) {
      EXPECT_NEAR(p.up.norm(), 1.0, 1e-12);
      labels.insert(p.label);
    }
    EXPECT_EQ(labels.size(), plan->size()) << "labels must be unique in plan " << count;
    EXPECT_GT(min_separation_deg(*plan), 30.0);
  }
}

TEST(PosePlan, RejectsUnknownCount) {
  EXPECT_FALSE(builtin_plan(7));
  EXPECT_EQ(builtin_plan(0).error().code, calib::ErrorCode::kInvalidArgument);
}

TEST(PosePlan, TwelveExcitesEveryAxisPairWithBothSigns) {
  auto plan = builtin_plan(12);
  ASSERT_TRUE(plan);
  for (int i = 0; i < 3; ++i) {
    for (int j = i + 1; j < 3; ++j) {
      bool pos = false;
      bool neg = false;
      for (const auto& p : *plan) {
        const double prod = p.up[i] * p.up[j];
        pos = pos || prod > 0.1;
        neg = neg || prod < -0.1;
      }
      EXPECT_TRUE(pos && neg) << "axes " << i << "," << j;
    }
  }
}

TEST(PosePlan, Labels) {
  EXPECT_EQ(label_for(Eigen::Vector3d::UnitZ()), "+Z up");
  EXPECT_EQ(label_for(-Eigen::Vector3d::UnitX()), "X down");
  EXPECT_EQ(label_for(Eigen::Vector3d(-1, 0, 1)), "X down, tilted 45° about Y toward +Z");
  EXPECT_EQ(label_for(Eigen::Vector3d(1, 1, -1)), "corner +X+Y-Z up");
  EXPECT_EQ(label_for(Eigen::Vector3d(0.1, 0.2, 0.97)).rfind("up = (", 0), 0U);
}

TEST(PosePlan, CustomPlanFromJson) {
  auto j = nlohmann::json::parse(R"([{"up":[0,0,2],"label":"flat"},{"up":[1,0,0]}])");
  auto plan = plan_from_json(j);
  ASSERT_TRUE(plan);
  ASSERT_EQ(plan->size(), 2U);
  EXPECT_EQ((*plan)[0].label, "flat");
  EXPECT_NEAR((*plan)[0].up.z(), 1.0, 1e-12);
  EXPECT_EQ((*plan)[1].label, "+X up");
  // Round trip.
  auto again = plan_from_json(plan_to_json(*plan));
  ASSERT_TRUE(again);
  EXPECT_EQ((*again)[0].label, "flat");
}

TEST(PosePlan, CustomPlanRejectsBadInput) {
  EXPECT_FALSE(plan_from_json(nlohmann::json::array()));
  EXPECT_FALSE(plan_from_json(nlohmann::json::parse(R"([{"up":[0,0,0]}])")));
  EXPECT_FALSE(plan_from_json(nlohmann::json::parse(R"([{"up":[0,1]}])")));
  EXPECT_FALSE(plan_from_json(nlohmann::json::parse(R"([{"up":["a",0,1]}])")));
  EXPECT_FALSE(plan_from_json(nlohmann::json::parse(R"({"x":1})")));
}

// Found by fuzz_options (tests/fuzz/corpus/fuzz_options/regress_stored_plan_roundtrip): a
// custom pose re-normalised on every decode moved its last bit, so a session's stored plan did
// not reload identically.
TEST(PosePlan, StoredPlanReloadsBitIdentically) {
  auto first = plan_from_json(nlohmann::json::parse(R"([{"up": [0, 1, 1]}, {"up": [0, 0, -1]}])"));
  ASSERT_TRUE(first);
  auto again = plan_from_json(plan_to_json(*first));
  ASSERT_TRUE(again);
  ASSERT_EQ(again->size(), first->size());
  for (std::size_t i = 0; i < first->size(); ++i) {
    EXPECT_EQ((*again)[i].up, (*first)[i].up) << i;  // exact, not near
    EXPECT_NEAR((*again)[i].up.norm(), 1.0, 1e-12);
  }
  EXPECT_EQ(plan_to_json(*again), plan_to_json(*first));
}

// Found by fuzz_options (tests/fuzz/corpus/fuzz_options/regress_huge_custom_direction): a
// direction with a component past 1e154 overflowed the norm, was normalised to [0, 0, 0] and
// stored, and the stored plan was refused on reload.
TEST(PosePlan, HugeDirectionsNormaliseToUnitVectors) {
  auto plan = plan_from_json(nlohmann::json::parse(R"([{"up": [4.4e219, 0, 1]}, {"up": [1e300, -1e300, 0]}])"));
  ASSERT_TRUE(plan);
  EXPECT_EQ((*plan)[0].up.x(), 1.0);
  EXPECT_LT((*plan)[0].up.z(), 1e-200);
  EXPECT_EQ((*plan)[0].label, "+X up");
  EXPECT_NEAR((*plan)[1].up.x(), std::sqrt(0.5), 1e-15);
  EXPECT_NEAR((*plan)[1].up.y(), -std::sqrt(0.5), 1e-15);
  auto again = plan_from_json(plan_to_json(*plan));
  ASSERT_TRUE(again);
  EXPECT_EQ(plan_to_json(*again), plan_to_json(*plan));
}
