// SPDX-License-Identifier: MIT
// Pose classifier: accepts pending poses within tolerance, refuses done and off-plan ones.
#include <gtest/gtest.h>

#include "calib/session/pose_classifier.hpp"

using namespace calib::session;

TEST(PoseClassifier, AcceptsTiltedPendingPose) {
  auto plan = *builtin_plan(6);
  std::vector<PoseStatus> st(plan.size(), PoseStatus::kPending);
  // +Z up, tilted by 5° (uncalibrated sensors are off by a few degrees).
  const Eigen::Vector3d m(16384 * std::sin(0.087), 0, 16384 * std::cos(0.087));
  auto c = classify_pose(m, plan, st, 15.0, 1000);
  EXPECT_EQ(c.kind, Classification::Kind::kAccept);
  EXPECT_EQ(plan[static_cast<std::size_t>(c.pose)].label, "+Z up");
  EXPECT_NEAR(c.angle_deg, 5.0, 0.1);
  EXPECT_TRUE(c.reason.empty());
}

TEST(PoseClassifier, RefusesDonePoseWithReason) {
  auto plan = *builtin_plan(6);
  std::vector<PoseStatus> st(plan.size(), PoseStatus::kPending);
  st[4] = PoseStatus::kDone;  // +Z up
  auto c = classify_pose(Eigen::Vector3d(0, 0, 16000), plan, st, 15.0, 1000);
  EXPECT_EQ(c.kind, Classification::Kind::kAlreadyDone);
  EXPECT_EQ(c.pose, 4);
  EXPECT_NE(c.reason.find("already done"), std::string::npos);
}

TEST(PoseClassifier, RefusesOffPlanWithNearestPose) {
  auto plan = *builtin_plan(6);
  std::vector<PoseStatus> st(plan.size(), PoseStatus::kPending);
  // 45° between +X and +Z is not a face.
  auto c = classify_pose(Eigen::Vector3d(1, 0, 1) * 11000, plan, st, 15.0, 1000);
  EXPECT_EQ(c.kind, Classification::Kind::kOffPlan);
  EXPECT_NEAR(c.angle_deg, 45.0, 0.01);
  EXPECT_NE(c.reason.find("not on the plan"), std::string::npos);
  // ... but the 18-pose plan has that edge.
  auto plan18 = *builtin_plan(18);
  std::vector<PoseStatus> st18(plan18.size(), PoseStatus::kPending);
  EXPECT_EQ(classify_pose(Eigen::Vector3d(1, 0, 1) * 11000, plan18, st18, 15.0, 1000).kind,
            Classification::Kind::kAccept);
}

TEST(PoseClassifier, TooWeakReading) {
  auto plan = *builtin_plan(6);
  std::vector<PoseStatus> st(plan.size(), PoseStatus::kPending);
  EXPECT_EQ(classify_pose(Eigen::Vector3d(3, 0, 2), plan, st, 15.0, 1000).kind, Classification::Kind::kTooWeak);
}
