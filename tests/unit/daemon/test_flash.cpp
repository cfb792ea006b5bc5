// Flash write-back: record conversion, generation handling, failure reporting, the
// verification verdict.
#include <gtest/gtest.h>

#include "calib/flash/record_convert.hpp"
#include "calib/flash/write_back.hpp"
#include "fake_device.hpp"

using namespace calib;

namespace {
solver::CalibrationResult result_for(const Eigen::Matrix3d& k, const Eigen::Vector3d& b) {
  solver::CalibrationResult r;
  r.model = solver::Model::kM9;
  r.matrix = k;
  r.bias = b;
  r.g_mps2 = 9.80665;
  r.matrix_std = Eigen::Matrix3d::Constant(1e-8);
  r.bias_std = Eigen::Vector3d::Constant(0.05);
  r.rms_norm_error_after = 2e-4;
  return r;
}
}  // namespace

TEST(FlashRecord, FromResultAndToJson) {
  auto r = result_for(test::truth_k(), Eigen::Vector3d(120, -85, 40));
  auto rec = flash::record_from_result(r, 7, 1700000000);
  ASSERT_TRUE(rec);
  EXPECT_EQ(rec->generation, 7U);
  EXPECT_EQ(rec->model_id, CAL_MODEL_M9);
  EXPECT_EQ(rec->flags, 0);
  EXPECT_FLOAT_EQ(rec->matrix[3], static_cast<float>(r.matrix(1, 0)));
  EXPECT_FLOAT_EQ(rec->bias[1], -85.0F);
  auto j = flash::calibration_json(*rec);
  EXPECT_EQ(j["generation"], 7);
  EXPECT_EQ(j["model"], "m9");
  EXPECT_EQ(j["matrix"].size(), 3U);
  EXPECT_TRUE(j["quadratic"].is_null());
  r.bias[0] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(flash::record_from_result(r, 1, 0));
  drivers::CalibrationState none;
  EXPECT_TRUE(flash::calibration_json(none).is_null());
}

TEST(FlashWriteBack, IncrementsGenerationAndReportsPrevious) {
  test::FakeDevice dev("A", test::truth_k(), Eigen::Vector3d::Zero(), 1.0, 1);
  auto r = result_for(test::truth_k(), Eigen::Vector3d(1, 2, 3));
  auto first = flash::write_back(dev, r, 1);
  ASSERT_TRUE(first);
  EXPECT_FALSE(first->previous_generation);
  EXPECT_EQ(first->generation, 1U);
  auto second = flash::write_back(dev, r, 2);
  ASSERT_TRUE(second);
  EXPECT_EQ(second->previous_generation, 1U);
  EXPECT_EQ(second->generation, 2U);
  EXPECT_EQ(dev.info().generation, 2U);
}

TEST(FlashWriteBack, NakNamesTheStepAndKeepsGeneration) {
  test::FakeDevice dev("A", test::truth_k(), Eigen::Vector3d::Zero(), 1.0, 1);
  auto r = result_for(test::truth_k(), Eigen::Vector3d(1, 2, 3));
  ASSERT_TRUE(flash::write_back(dev, r, 1));
  dev.set_nak_writes(true);
  auto failed = flash::write_back(dev, r, 2);
  ASSERT_FALSE(failed);
  EXPECT_EQ(failed.error().step, "commit");
  EXPECT_EQ(failed.error().error.code, ErrorCode::kNak);
  EXPECT_EQ(failed.error().generation_kept, 1U);
  EXPECT_EQ(dev.info().generation, 1U);
}

TEST(FlashWriteBack, RestorePreviousWritesOldParametersAsNewGeneration) {
  test::FakeDevice dev("A", test::truth_k(), Eigen::Vector3d::Zero(), 1.0, 1);
  auto r = result_for(test::truth_k(), Eigen::Vector3d(1, 2, 3));
  auto first = flash::write_back(dev, r, 1);
  ASSERT_TRUE(first);
  auto r2 = result_for(test::truth_k() * 1.1, Eigen::Vector3d(9, 9, 9));
  auto second = flash::write_back(dev, r2, 2);
  ASSERT_TRUE(second && second->previous_record);
  auto restored = flash::restore_previous(dev, *second->previous_record, second->generation);
  ASSERT_TRUE(restored);
  EXPECT_EQ(*restored, 3U);
  EXPECT_FLOAT_EQ(dev.info().record.bias[0], 1.0F);
}

TEST(FlashVerify, ToleranceComesFromNoiseFitAndParameters) {
  auto r = result_for(test::truth_k(), Eigen::Vector3d::Zero());
  const Eigen::Matrix3d cov = Eigen::Matrix3d::Identity() * (0.01 * 0.01);  // 0.01 m/s² per sample
  // Tolerance: 4·sqrt(1e-4/100 + (2e-4)² + σ_param²) + 1e-5·g, with σ_param ≈ 0.03 µ-scale and
  // bias 0.05 counts · 6e-4 m/s²/count ≈ 3e-5 m/s².
  auto ok = flash::check_verification(Eigen::Vector3d(0, 0, 9.80665 + 0.0005), cov, 100, r);
  EXPECT_TRUE(ok.passed);
  EXPECT_GT(ok.tolerance_mps2, 4 * 1e-3);
  EXPECT_LT(ok.tolerance_mps2, 6e-3);
  auto bad = flash::check_verification(Eigen::Vector3d(0, 0, 9.80665 * 1.01), cov, 100, r);
  EXPECT_FALSE(bad.passed);
  EXPECT_NEAR(bad.error_mps2, 0.0980665, 1e-9);
  auto none = flash::check_verification(Eigen::Vector3d::Zero(), cov, 0, r);
  EXPECT_FALSE(none.passed);
}
