// SPDX-License-Identifier: MIT
// The Export document and its text forms: the YAML (yaml-cpp) parses back to the same values
// as the JSON (strings stay strings, numbers numbers, null null), the CSV has one row per
// device and pose window, and an unknown format is refused.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include "session_export.hpp"

using namespace calib;

namespace {

service::ExportInput sample_input() {
  service::ExportInput in;
  in.session.id = "20260101T000000Z-abcd";
  in.session.state = "done";
  in.session.created_s = 1.7e9;
  in.session.ids = {"MOCK-7-0"};
  in.session.options = {{"plan", "12"}, {"poses", {{{"up", {0, 0, 1}}, {"label", "+Z \"up\""}}}}};
  solver::PoseWindow w;
  w.mean = Eigen::Vector3d(1.5, -2.0, 2048.25);
  w.cov = Eigen::Matrix3d::Identity() * 4.0;
  w.n = 200;
  w.temp_c = std::numeric_limits<double>::quiet_NaN();
  w.t_start_s = 1.0;
  w.t_end_s = 3.0;
  in.windows["MOCK-7-0"][0] = w;
  in.pose_status[0] = "done";
  in.results = {{{"serial", "MOCK-7-0"}, {"written", true}, {"generation", nullptr}}};
  return in;
}

}  // namespace

TEST(Export, YamlParsesBackToTheJsonValues) {
  const auto doc = service::export_document(sample_input());
  auto text = service::render_export(doc, "yaml");
  ASSERT_TRUE(text);
  EXPECT_TRUE(text->starts_with("# calibd session export")) << *text;
  const YAML::Node y = YAML::Load(*text);
  EXPECT_EQ(y["session"].as<std::string>(), "20260101T000000Z-abcd");
  EXPECT_EQ(y["options"]["plan"].as<std::string>(), "12");  // a string, though it looks like a number
  EXPECT_EQ(y["options"]["plan"].Tag(), "!");               // double-quoted in the text
  EXPECT_EQ(y["poses"][0]["label"].as<std::string>(), "+Z \"up\"");
  EXPECT_DOUBLE_EQ(y["poses"][0]["devices"]["MOCK-7-0"]["mean"][2].as<double>(), 2048.25);
  EXPECT_EQ(y["poses"][0]["devices"]["MOCK-7-0"]["n"].as<int>(), 200);
  EXPECT_TRUE(y["poses"][0]["devices"]["MOCK-7-0"]["temp_c"].IsNull());
  EXPECT_TRUE(y["results"][0]["generation"].IsNull());
  EXPECT_TRUE(y["results"][0]["written"].as<bool>());
  EXPECT_TRUE(y["wall_s"].IsNull());
}

TEST(Export, CsvRowPerWindowAndUnknownFormatRefused) {
  const auto doc = service::export_document(sample_input());
  auto csv = service::render_export(doc, "csv");
  ASSERT_TRUE(csv);
  EXPECT_EQ(std::count(csv->begin(), csv->end(), '\n'), 2);
  EXPECT_NE(csv->find("\"+Z \"\"up\"\"\""), std::string::npos) << *csv;
  auto json = service::render_export(doc, "json");
  ASSERT_TRUE(json);
  EXPECT_EQ(nlohmann::json::parse(*json), doc);
  EXPECT_FALSE(service::render_export(doc, "xml"));
}
