// SPDX-License-Identifier: MIT
// The Export document and its text forms: the YAML (yaml-cpp) parses back to the same values
// as the JSON (strings stay strings, numbers numbers, null null) without the progress events,
// the CSV has one row per device and pose window with that device's K and b and their 1σ, the
// Kalibr form is M = s0·K⁻¹ in m/s², and an unknown format is refused.
#include <gtest/gtest.h>
#include <yaml-cpp/yaml.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <sstream>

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

namespace {

// A result of the solve JSON shape with the fields the CSV and Kalibr forms read.
nlohmann::json m9_result() {
  return {{"model", "m9"},
          {"method", "autocal"},
          {"accepted", true},
          {"g_mps2", 9.80665},
          {"matrix", {{0.0006, 0.0, 0.0}, {0.000002, 0.0005, 0.0}, {-0.000001, -0.000003, 0.0004}}},
          {"matrix_std", {{1e-7, 0.0, 0.0}, {2e-7, 3e-7, 0.0}, {4e-7, 5e-7, 6e-7}}},
          {"bias", {12.5, -7.25, 3.0}},
          {"bias_std", {0.5, 0.25, 0.125}},
          {"scale_factors", {0.0006, 0.0005, 0.0004}}};
}

service::ExportInput input_with_result() {
  service::ExportInput in = sample_input();
  in.results = {{{"id", "MOCK-7-0"}, {"serial", "MOCK-7-0"}, {"result", m9_result()}, {"written", false}}};
  return in;
}

}  // namespace

TEST(Export, YamlLeavesOutProgressEventsAndCountsThem) {
  service::ExportInput in = sample_input();
  in.events = {{{"seq", 1}, {"type", "state"}},
               {{"seq", 2}, {"type", "progress"}},
               {{"seq", 3}, {"type", "progress"}},
               {{"seq", 4}, {"type", "pose_done"}}};
  const auto doc = service::export_document(in);
  auto text = service::render_export(doc, "yaml");
  ASSERT_TRUE(text);
  const YAML::Node y = YAML::Load(*text);
  ASSERT_EQ(y["events"].size(), 2U);
  EXPECT_EQ(y["events"][0]["type"].as<std::string>(), "state");
  EXPECT_EQ(y["events"][1]["type"].as<std::string>(), "pose_done");
  EXPECT_EQ(y["progress_events_omitted"].as<int>(), 2);
  EXPECT_EQ(text->find("progress\""), std::string::npos) << *text;
  // The JSON form keeps every event.
  EXPECT_EQ(nlohmann::json::parse(*service::render_export(doc, "json"))["events"].size(), 4U);
}

TEST(Export, CsvRowsCarryTheDevicesParametersWithTheirSigma) {
  const auto doc = service::export_document(input_with_result());
  auto csv = service::render_export(doc, "csv");
  ASSERT_TRUE(csv);
  std::istringstream lines(*csv);
  std::string header;
  std::string row;
  std::getline(lines, header);
  std::getline(lines, row);
  auto split = [](const std::string& s) {
    std::vector<std::string> cells;
    std::string cell;
    bool quoted = false;
    for (char c : s) {
      if (c == '"') quoted = !quoted;
      if (c == ',' && !quoted) {
        cells.push_back(cell);
        cell.clear();
      } else {
        cell += c;
      }
    }
    cells.push_back(cell);
    return cells;
  };
  const auto names = split(header);
  const auto cells = split(row);
  ASSERT_EQ(names.size(), cells.size()) << *csv;
  EXPECT_EQ(names[0], "session");  // the pose columns stay first, in their order
  EXPECT_EQ(names[14], "t_end_s");
  auto cell = [&](const std::string& name) {
    const auto it = std::find(names.begin(), names.end(), name);
    EXPECT_NE(it, names.end()) << name;
    return it == names.end() ? std::string() : cells[static_cast<std::size_t>(it - names.begin())];
  };
  EXPECT_EQ(cell("model"), "m9");
  EXPECT_EQ(cell("accepted"), "true");
  EXPECT_DOUBLE_EQ(std::stod(cell("K00")), 0.0006);
  EXPECT_DOUBLE_EQ(std::stod(cell("K21")), -0.000003);
  EXPECT_DOUBLE_EQ(std::stod(cell("K22_std")), 6e-7);
  EXPECT_DOUBLE_EQ(std::stod(cell("b1")), -7.25);
  EXPECT_DOUBLE_EQ(std::stod(cell("b2_std")), 0.125);

  // A device without a result has the same columns, empty.
  const auto bare = service::render_export(service::export_document(sample_input()), "csv");
  std::istringstream bare_lines(*bare);
  std::getline(bare_lines, header);
  std::getline(bare_lines, row);
  const auto bare_cells = split(row);
  ASSERT_EQ(bare_cells.size(), names.size());
  EXPECT_EQ(bare_cells.back(), "");
}

TEST(Export, KalibrFormIsTheInverseModelInMps2) {
  service::ExportInput in = input_with_result();
  in.units_per_g["MOCK-7-0"] = 16384.0;
  auto text = service::render_export(service::export_document(in), "kalibr");
  ASSERT_TRUE(text);
  EXPECT_TRUE(text->starts_with("# calibd session")) << *text;
  const YAML::Node y = YAML::Load(*text);
  const YAML::Node imu = y["imu0"];
  ASSERT_TRUE(imu) << *text;
  EXPECT_EQ(imu["model"].as<std::string>(), "scale-misalignment");
  // a_m = s0·u with s0 = g / 16384:  M = s0·K⁻¹,  b_a = s0·b.
  const double s0 = 9.80665 / 16384.0;
  Eigen::Matrix3d k;
  k << 0.0006, 0.0, 0.0, 0.000002, 0.0005, 0.0, -0.000001, -0.000003, 0.0004;
  const Eigen::Matrix3d m = s0 * k.inverse();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) EXPECT_NEAR(imu["accelerometers"]["M"][r][c].as<double>(), m(r, c), 1e-9) << r << c;
  }
  EXPECT_DOUBLE_EQ(imu["accelerometers"]["M"][0][1].as<double>(), 0.0);  // lower triangular, like Kalibr's
  EXPECT_EQ(text->find("-0,"), std::string::npos) << *text;              // and its zeros are not −0
  EXPECT_NEAR(imu["calibd"]["bias_mps2"][1].as<double>(), s0 * -7.25, 1e-12);
  EXPECT_NEAR(imu["calibd"]["input_units_to_mps2"].as<double>(), s0, 1e-15);
  // The window: 200 samples over 2 s (99.5 Hz), variance 4 units² per axis.
  EXPECT_NEAR(imu["update_rate"].as<double>(), 199.0 / 2.0, 1e-9);
  EXPECT_NEAR(imu["accelerometer_noise_density"].as<double>(), s0 * 2.0 / std::sqrt(99.5), 1e-12);

  // Without the device's nominal sensitivity: the fitted mean scale, and it says so.
  auto fallback = YAML::Load(*service::render_export(service::export_document(input_with_result()), "kalibr"));
  EXPECT_NEAR(fallback["imu0"]["calibd"]["input_units_to_mps2"].as<double>(), 0.0005, 1e-12);
  EXPECT_NE(fallback["imu0"]["calibd"]["input_units_to_mps2_source"].as<std::string>().find("fitted"),
            std::string::npos);
  // No result: no entry.
  auto none = service::render_export(service::export_document(sample_input()), "kalibr");
  EXPECT_NE(none->find("no device has a result"), std::string::npos) << *none;
}

TEST(Export, SamplesCsvHasOneRowPerStoredSample) {
  const std::map<std::string, std::map<int, nlohmann::json>> samples = {
      {"S1", {{0, {{1000, 1, -2, 16384, 24.5}, {2000, 3, -4, 16383, nullptr}}}}}};
  const std::string csv = service::render_samples_csv("sess", samples);
  EXPECT_EQ(csv,
            "session,serial,pose,t_us,x,y,z,temp_c\n"
            "sess,S1,0,1000,1,-2,16384,24.5\n"
            "sess,S1,0,2000,3,-4,16383,\n");
}
