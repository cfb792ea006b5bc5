// SPDX-License-Identifier: MIT
// calibctl's report pieces, as pure functions: the calibrated model and the per-pose numbers
// (before/after, per-axis), the equal-area projection, drift series, the SVG builders, the page
// (self-contained, escaped, carrying the result's numbers), the history table and the offline
// re-fit of a stored session.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>

#include "history_text.hpp"
#include "report_html.hpp"
#include "report_model.hpp"
#include "report_svg.hpp"
#include "resolve.hpp"

using namespace calib::calibctl;
using namespace calib::calibctl::report;
using nlohmann::json;

namespace {

constexpr double kG = 9.80665;

// Six faces of a device with K = diag(k) and offset b, exactly (no noise), counts_per_g 1000.
struct Synthetic {
  Eigen::Matrix3d k = Eigen::Vector3d(kG / 1010.0, kG / 990.0, kG / 1000.0).asDiagonal();
  Eigen::Vector3d b{15.0, -8.0, 4.0};
  std::vector<Eigen::Vector3d> ups = {Eigen::Vector3d::UnitX(),  -Eigen::Vector3d::UnitX(), Eigen::Vector3d::UnitY(),
                                      -Eigen::Vector3d::UnitY(), Eigen::Vector3d::UnitZ(),  -Eigen::Vector3d::UnitZ()};
  Eigen::Vector3d raw(const Eigen::Vector3d& up) const { return k.inverse() * (kG * up) + b; }
};

json vec(const Eigen::Vector3d& v) {
  return {v.x(), v.y(), v.z()};
}

// An Export document of one device "S1" with the six faces done.
json export_doc(const Synthetic& s) {
  json poses = json::array();
  const char* labels[] = {"+X up", "-X up", "+Y up", "-Y up", "+Z up", "-Z up"};
  for (std::size_t i = 0; i < s.ups.size(); ++i) {
    poses.push_back({{"index", i},
                     {"label", labels[i]},
                     {"gravity", vec(s.ups[i])},
                     {"status", "done"},
                     {"devices",
                      {{"S1",
                        {{"mean", vec(s.raw(s.ups[i]))},
                         {"cov", {{4.0, 0.0, 0.0}, {0.0, 4.0, 0.0}, {0.0, 0.0, 4.0}}},
                         {"n", 200},
                         {"temp_c", 24.5},
                         {"t_start_s", 10.0 * i},
                         {"t_end_s", 10.0 * i + 2.0}}}}}});
  }
  return {{"session", "S-1"},
          {"state", "done"},
          {"created_s", 1.8e9},
          {"wall_s", 60.0},
          {"devices", {"S1"}},
          {"options",
           {{"plan", "6"},
            {"model", "m6"},
            {"method", "six-position"},
            {"g_mps2", kG},
            {"g_source", "given"},
            {"tolerance_mg", 5.0},
            {"uid", 4242},
            {"poses", json::array()}}},
          {"poses", poses},
          {"results", json::array()},
          {"events", json::array()},
          {"nominal_units_per_g", {{"S1", 1000.0}}}};
}

// The result of solving that document (the real solver), as the daemon stores it.
json solved_doc(const Synthetic& s) {
  json doc = export_doc(s);
  auto in = resolve_input(doc, "", "", "");
  EXPECT_TRUE(in) << in.error().message;
  auto r = calib::solver::solve(in->poses, in->options);
  EXPECT_TRUE(r) << r.error().message;
  json result = resolve_json(*r, *in, "S-1");
  result["reasons"] = json::array();
  result["warnings"] = {{{"code", "low_redundancy"}, {"detail", "only <6> poses & \"few\" spare"}}};
  doc["results"] = {{{"id", "S1"}, {"serial", "S1"}, {"result", result}, {"written", true}, {"generation", 2}}};
  return doc;
}

}  // namespace

TEST(ReportModel, CalibratedAppliesKBiasAndQuadratic) {
  const json r = {{"matrix", {{2.0, 0.0, 0.0}, {1.0, 3.0, 0.0}, {0.0, 0.0, 4.0}}},
                  {"bias", {1.0, 1.0, 1.0}},
                  {"quadratic", {0.5, 0.0, 0.0}}};
  const Eigen::Vector3d a = calibrated(r, Eigen::Vector3d(3.0, 2.0, 1.0));
  // ũ = (2, 1, 0); ũ + q∘ũ² = (4, 1, 0)
  EXPECT_DOUBLE_EQ(a.x(), 8.0);
  EXPECT_DOUBLE_EQ(a.y(), 7.0);
  EXPECT_DOUBLE_EQ(a.z(), 0.0);
}

TEST(ReportModel, EqualAreaMapsHemispheresToUnitDiscsPreservingArea) {
  const DiscPoint top = equal_area(Eigen::Vector3d::UnitZ());
  EXPECT_TRUE(top.upper);
  EXPECT_NEAR(std::hypot(top.x, top.y), 0.0, 1e-12);
  const DiscPoint bottom = equal_area(-Eigen::Vector3d::UnitZ());
  EXPECT_FALSE(bottom.upper);
  const DiscPoint x = equal_area(Eigen::Vector3d::UnitX());
  EXPECT_NEAR(x.x, 1.0, 1e-12);  // the equator is the rim
  // A cap of colatitude 60° holds half the hemisphere's area: radius² = 1/2 on the disc.
  const double th = M_PI / 3.0;
  const DiscPoint cap = equal_area(Eigen::Vector3d(std::sin(th), 0.0, -std::cos(th)));
  EXPECT_FALSE(cap.upper);
  EXPECT_NEAR(cap.x * cap.x + cap.y * cap.y, 0.5, 1e-12);
}

TEST(ReportModel, PosesBeforeAfterAndPerAxisResiduals) {
  const Synthetic s;
  const json doc = solved_doc(s);
  const json& result = doc["results"][0]["result"];
  const PoseAnalysis a = analyse_poses(result, doc, "S1", 1000.0);
  ASSERT_EQ(a.poses.size(), 6U);
  EXPECT_TRUE(a.axis_residual_known);  // six-position knows the orientations
  EXPECT_EQ(a.before_scale_source, "nominal sensitivity");
  for (std::size_t i = 0; i < 6; ++i) {
    const auto& p = a.poses[i];
    EXPECT_EQ(p.index, static_cast<int>(i));
    EXPECT_EQ(p.label, doc["poses"][i]["label"].get<std::string>());
    // Before: the nominal 1000 counts/g against the true 990..1010 and the offset.
    EXPECT_NEAR(p.before_mps2, kG / 1000.0 * s.raw(s.ups[i]).norm() - kG, 1e-9);
    EXPECT_GT(std::abs(p.before_mps2), 0.01);
    // After: exact data, exact fit; the stored residual agrees with the recomputed one.
    EXPECT_NEAR(p.after_mps2, 0.0, 1e-6);
    EXPECT_NEAR(p.after_mps2, result["poses"][i]["residual"].get<double>(), 1e-9);
    EXPECT_LT(p.axis_residual.norm(), 1e-6);
    EXPECT_NEAR((p.direction - s.ups[i]).norm(), 0.0, 1e-6);
  }
  // Without the nominal: the mean norm rule, labelled as such.
  EXPECT_EQ(analyse_poses(result, doc, "S1", 0.0).before_scale_source, "mean norm of the poses");
}

TEST(ReportModel, DriftSeriesFollowTheSessionsOfTheSameModel) {
  auto entry = [](const char* id, double created, const char* model, double k00) {
    return json{{"session", id},
                {"created_s", created},
                {"outcome",
                 {{"result",
                   {{"model", model},
                    {"matrix", {{k00, 0.0, 0.0}, {0.0, 1.0, 0.0}, {0.0, 0.0, 1.0}}},
                    {"matrix_std", {{0.01, 0.0, 0.0}, {0.0, 0.01, 0.0}, {0.0, 0.0, 0.01}}},
                    {"bias", {1.0, 2.0, 3.0}},
                    {"bias_std", {0.1, 0.1, 0.1}}}}}}};
  };
  const json history = {{"sessions",
                         {entry("a", 1.0, "m6", 1.00),
                          entry("b", 2.0, "m9", 5.0),
                          entry("c", 3.0, "m6", 1.02),
                          {{"session", "d"}, {"outcome", nullptr}}}}};
  const auto series = drift_series(history, "m6");
  ASSERT_EQ(series.size(), 6U);  // K00 K11 K22 b0 b1 b2
  EXPECT_EQ(series[0].name, "K00");
  EXPECT_EQ(series[0].values, (std::vector<double>{1.00, 1.02}));
  EXPECT_EQ(series[0].sessions, (std::vector<std::string>{"a", "c"}));
  EXPECT_EQ(series[3].name, "b0");
  EXPECT_EQ(drift_series(history, "").front().values.size(), 3U);
}

TEST(ReportSvg, EscapesColoursAndShapes) {
  EXPECT_EQ(xml_escape("<a href=\"x\">&'"), "&lt;a href=&quot;x&quot;&gt;&amp;&#39;");
  EXPECT_EQ(colour_for(0.0), "#3163ce");
  EXPECT_EQ(colour_for(1.0), "#c82828");
  EXPECT_EQ(colour_for(NAN), "#3163ce");
  const std::string bars = svg_bars(
      {"t <1>", "mg", {"p1", "p2"}, {{"after", "#000000", {1.5, -2.5}}, {"before", "#ffffff", {3.0, 4.0}}}, "pose"});
  EXPECT_TRUE(bars.starts_with("<svg "));
  EXPECT_TRUE(bars.ends_with("</svg>"));
  EXPECT_NE(bars.find("t &lt;1&gt;"), std::string::npos);
  EXPECT_EQ(std::count(bars.begin(), bars.end(), '\n'), 0);
  std::size_t rects = 0;
  for (std::size_t at = bars.find("<rect"); at != std::string::npos; at = bars.find("<rect", at + 1)) ++rects;
  EXPECT_EQ(rects, 4U + 2U);  // four bars and two legend swatches
  EXPECT_EQ(svg_sparkline({1.0}, {0.1}), "");
  EXPECT_NE(svg_sparkline({1.0, 2.0, 1.5}, {0.1, 0.1, 0.1}).find("<polyline"), std::string::npos);
  const std::string proj = svg_projection(
      "p", {{equal_area(Eigen::Vector3d::UnitZ()), 2.0, "+Z"}, {equal_area(-Eigen::Vector3d::UnitZ()), -1.0, "-Z"}},
      "mg");
  EXPECT_NE(proj.find("fill=\"#c82828\""), std::string::npos);  // the largest |value| is red
}

TEST(ReportHtml, SelfContainedPageWithIdentityVerdictNumbersAndPlots) {
  const Synthetic s;
  json doc = solved_doc(s);
  doc["events"] = {{{"type", "progress"}, {"time_s", 1.8e9 + 1.0}, {"prompt", {{"stillness", 0.2}}}},
                   {{"type", "progress"}, {"time_s", 1.8e9 + 2.0}, {"prompt", {{"stillness", 0.9}}}},
                   {{"type", "retry"}, {"time_s", 1.8e9 + 3.0}, {"retry", {{"reason", "off_plan"}, {"detail", "27°"}}}},
                   {{"type", "finished"}, {"time_s", 1.8e9 + 60.0}}};
  json history = {{"sessions", json::array()},
                  {"flash_writes",
                   {{{"session", "S-1"},
                     {"uid", 0},
                     {"time_s", 1.8e9 + 50.0},
                     {"old_generation", 1},
                     {"new_generation", 2},
                     {"error", nullptr}}}}};
  for (double k00 : {0.00975, 0.00971}) {
    json old = doc["results"][0];
    old["result"]["matrix"][0][0] = k00;
    history["sessions"].push_back({{"session", fmt::format("old-{}", k00)}, {"created_s", 1.7e9}, {"outcome", old}});
  }
  history["sessions"].push_back({{"session", "S-1"}, {"created_s", 1.8e9}, {"outcome", doc["results"][0]}});
  const json input = {{"export", doc},
                      {"histories", {{"S1", history}}},
                      {"software", {{"calibctl", "0.1.0"}, {"calibd", "0.1.0"}}},
                      {"operator", {{"uid", 4242}, {"user", "lab<op>"}}},
                      {"generated_s", 1.8e9 + 100.0}};
  const std::string html = build_report_html(input);
  EXPECT_TRUE(html.starts_with("<!DOCTYPE html>"));
  for (const char* external : {"http:", "https:", "<script", "src=", "href=", "url(", "@import", "<link", "<img"}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
  const json& r = doc["results"][0]["result"];
  for (int i = 0; i < 3; ++i) {
    EXPECT_NE(html.find(fmt::format("{:.8g}", r["matrix"][i][i].get<double>())), std::string::npos) << i;
    EXPECT_NE(html.find(fmt::format("{:.8g}", r["bias"][i].get<double>())), std::string::npos) << i;
  }
  EXPECT_NE(html.find("ACCEPTED"), std::string::npos);
  EXPECT_NE(html.find("uid 4242 (lab&lt;op&gt;)"), std::string::npos);
  EXPECT_NE(html.find("calibctl 0.1.0, calibd 0.1.0"), std::string::npos);
  EXPECT_NE(html.find("given by the operator"), std::string::npos);
  EXPECT_NE(html.find("24.50 … 24.50 °C"), std::string::npos);
  EXPECT_NE(html.find("only &lt;6&gt; poses &amp; &quot;few&quot; spare"), std::string::npos);
  EXPECT_NE(html.find("<td>1</td><td>2</td>"), std::string::npos);  // flash generation before / after
  EXPECT_NE(html.find("Cramér–Rao"), std::string::npos);
  EXPECT_NE(html.find("off_plan"), std::string::npos);
  EXPECT_NE(html.find("3 sessions of this device"), std::string::npos);
  std::size_t svgs = 0;
  for (std::size_t at = html.find("<svg"); at != std::string::npos; at = html.find("<svg", at + 1)) ++svgs;
  // ‖a‖−g bars, per-axis bars, projection, stillness trace, and one sparkline per drift row.
  EXPECT_EQ(svgs, 4U + 6U);
}

TEST(ReportHtml, SaysWhatIsMissingInsteadOfDrawingNothing) {
  json doc = export_doc(Synthetic{});
  doc["poses"][0]["devices"]["S1"]["temp_c"] = nullptr;
  for (auto& p : doc["poses"]) p["devices"]["S1"]["temp_c"] = nullptr;
  doc["results"] = {{{"id", "S1"}, {"serial", "S1"}, {"result", nullptr}, {"error", "solve: kNumerical: singular"}}};
  const std::string html = build_report_html({{"export", doc}, {"generated_s", 0.0}});
  EXPECT_NE(html.find("NO RESULT"), std::string::npos);
  EXPECT_NE(html.find("solve: kNumerical: singular"), std::string::npos);
  EXPECT_NE(html.find("not reported by the device"), std::string::npos);
  EXPECT_NE(html.find("no stillness trace"), std::string::npos);
  EXPECT_NE(html.find("No history of this device"), std::string::npos);
}

TEST(HistoryText, ListsSessionsAndFlashWrites) {
  const json h = {
      {"device", "MOCK-7-0"},
      {"serial", "MOCK-7-0"},
      {"sessions",
       {{{"session", "A"},
         {"state", "done"},
         {"created_s", 0.0},
         {"plan", "6"},
         {"model", "m6"},
         {"method", "six-position"},
         {"owner_uid", 0},
         {"outcome", {{"generation", 1}, {"result", {{"accepted", true}, {"rms_norm_error_after", 1e-3}}}}}},
        {{"session", "B"},
         {"state", "aborted"},
         {"created_s", 60.0},
         {"plan", "12"},
         {"model", "m9"},
         {"method", "autocal"},
         {"owner_uid", 7},
         {"outcome", nullptr}}}},
      {"flash_writes",
       {{{"session", nullptr},
         {"uid", 0},
         {"time_s", 30.0},
         {"old_generation", nullptr},
         {"new_generation", 1},
         {"error", nullptr}}}}};
  const std::string t = format_history(h);
  EXPECT_NE(t.find("2 session(s), 1 flash write(s)"), std::string::npos) << t;
  EXPECT_NE(t.find("accepted"), std::string::npos);
  EXPECT_NE(t.find("1.000e-03"), std::string::npos);
  EXPECT_NE(t.find("aborted"), std::string::npos);
  EXPECT_NE(t.find("(direct)"), std::string::npos);
  EXPECT_NE(t.find("1970-01-01 00:00:30Z"), std::string::npos);
  EXPECT_LT(t.find("A "), t.find("B "));
}

TEST(Resolve, RefitsTheStoredWindowsWithAnotherModel) {
  const Synthetic s;
  json doc = export_doc(s);
  doc["poses"][5]["status"] = "skipped";  // a skipped pose's window is not used
  auto in = resolve_input(doc, "S1", "m6", "known");
  ASSERT_TRUE(in) << in.error().message;
  EXPECT_EQ(in->serial, "S1");
  ASSERT_EQ(in->poses.size(), 5U);
  ASSERT_TRUE(in->poses[2].gravity_dir);
  EXPECT_TRUE(in->poses[2].gravity_dir->isApprox(Eigen::Vector3d::UnitY()));
  EXPECT_EQ(in->options.g_source, "given");
  EXPECT_DOUBLE_EQ(in->options.nominal_units_per_g, 1000.0);
  auto r = calib::solver::solve(in->poses, in->options);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->model, calib::solver::Model::kM6);
  for (int i = 0; i < 3; ++i) {
    EXPECT_NEAR(r->matrix(i, i), s.k(i, i), 1e-9 * s.k(i, i));
    EXPECT_NEAR(r->bias(i), s.b(i), 1e-6);
  }
  const json j = resolve_json(*r, *in, "S-1");
  EXPECT_EQ(j["input"], "session:S-1");
  EXPECT_EQ(j["poses"].size(), 5U);

  EXPECT_EQ(resolve_input(doc, "S1", "m7", "known").error().code, calib::ErrorCode::kInvalidArgument);
  EXPECT_EQ(resolve_input(doc, "S1", "m12", "autocal").error().code, calib::ErrorCode::kInvalidArgument);
  EXPECT_EQ(resolve_input(doc, "S9", "", "").error().code, calib::ErrorCode::kNotFound);
}
