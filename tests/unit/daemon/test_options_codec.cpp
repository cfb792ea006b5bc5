// SPDX-License-Identifier: MIT
// The session options codec's type checks (issue 13, finding 10): a known field of the wrong
// type is an error naming the parameter, never silently ignored.
#include <gtest/gtest.h>

#include "calib/session/options_codec.hpp"

namespace calib::session {
namespace {

using nlohmann::json;

std::string refused_parameter(const json& request) {
  auto r = decode_options(request, SessionOptions{}, OptionsSource::kRequest);
  return r ? std::string("(accepted)") : r.error().parameter;
}

TEST(OptionsCodec, MalformedThresholdsAreAnInvalidParameter) {
  EXPECT_EQ(refused_parameter({{"thresholds", "strict"}}), "thresholds");
  EXPECT_EQ(refused_parameter({{"thresholds", json::array({1, 2})}}), "thresholds");
  EXPECT_EQ(refused_parameter({{"thresholds", 15}}), "thresholds");
  EXPECT_EQ(refused_parameter({{"thresholds", {{"still_s", "1"}}}}), "thresholds.still_s");
  EXPECT_EQ(refused_parameter({{"thresholds", {{"pose_tolerance_deg", -3}}}}), "thresholds.pose_tolerance_deg");
  EXPECT_EQ(refused_parameter({{"thresholds", nullptr}}), "(accepted)");  // null: not given
  EXPECT_EQ(refused_parameter({{"thresholds", {{"still_s", 1.0}}}}), "(accepted)");
  auto cfg = decode_options({{"thresholds", true}}, SessionOptions{}, OptionsSource::kConfig);
  ASSERT_FALSE(cfg);
  EXPECT_EQ(cfg.error().parameter, "thresholds");
  EXPECT_EQ(cfg.error().reason, "expected an object");
}

TEST(OptionsCodec, WrongTypedFieldsAreRefused) {
  EXPECT_EQ(refused_parameter({{"collect_s", "2"}}), "collect_s");
  EXPECT_EQ(refused_parameter({{"write", 1}}), "write");
  EXPECT_EQ(refused_parameter({{"plan", 6}}), "plan");
  EXPECT_EQ(refused_parameter({{"model", json::array()}}), "model");
  EXPECT_EQ(refused_parameter({{"g_mps2", "9.81"}}), "g_mps2");
  EXPECT_EQ(refused_parameter({{"plan", "custom"}, {"poses", "up"}}), "poses");
  EXPECT_EQ(refused_parameter({{"unknown_field", "x"}}), "(accepted)");  // unknown fields stay ignored
}

// Found by fuzz_options (corpus regress_plan_digits_overflow): a long digit run as the plan name
// overflowed an int while being parsed (UB; UBSan aborts).
TEST(OptionsCodec, LongNumericPlanNamesAreRefusedWithoutOverflow) {
  EXPECT_EQ(refused_parameter({{"plan", "99999999999999999999"}}), "plan");
  EXPECT_EQ(refused_parameter({{"plan", "cu8888888888888888888888stom"}}), "plan");
  EXPECT_EQ(refused_parameter({{"plan", "06"}}), "plan");
  EXPECT_EQ(refused_parameter({{"plan", "7"}}), "plan");
  EXPECT_EQ(refused_parameter({{"plan", "6"}, {"model", "m6"}}), "(accepted)");
  EXPECT_EQ(refused_parameter({{"plan", "26"}}), "(accepted)");
}

}  // namespace
}  // namespace calib::session
