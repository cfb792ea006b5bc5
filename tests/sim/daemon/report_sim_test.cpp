// SPDX-License-Identifier: MIT
// Reports and history through the real binaries (issue 12 §5): two short rig-driven sessions
// of a mock device (the second writes flash), then
//  - `calibctl report` writes one self-contained page with the result's numbers, which headless
//    Chromium renders (screenshot not blank, the numbers in the DOM text); without Chromium the
//    rendering test says so and skips;
//  - `calibctl history` lists both sessions and the flash write (table and --json);
//  - `export --format kalibr|csv|yaml` carry the parameters (yaml without progress events), and
//    `--format samples` the raw samples of every window;
//  - `calibctl resolve` re-fits the stored windows: the session's own model and method give the
//    session's result, another model its own.
#include <fmt/format.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <memory>

#include "session_control_harness.hpp"

using namespace calib::simtest;

namespace {

struct Bench {
  TempDir dir;
  std::unique_ptr<Process> mock;
  std::unique_ptr<Process> calibd;
  std::string serial;
  std::string first;   // session without a write
  std::string second;  // session that wrote flash
  json result;         // the second session's result
  std::string html;    // dir/report.html
  std::string setup_error;
};

Bench* bench = nullptr;

std::string sock() {
  return bench->dir / "calibd.sock";
}

// One calibrate run, m12 six-position on the six faces; the --json object or null.
json calibrate(bool write, const std::string& out) {
  std::vector<std::string> args = {
      "calibrate", "--socket", sock(),         bench->serial, "--plan", "6",     "--model",
      "m12",       "--method", "six-position", "--collect-s", "0.5",    "--rig", "unix:" + (bench->dir / "rig.sock"),
      "--g",       "9.8062",   "--json"};
  if (write) {
    args.push_back("--write");
    args.push_back("--yes");
  }
  auto [rc, text] = run_calibctl(bench->dir, args, 180, out);
  const auto brace = text.find('{');
  if (rc != 0 || brace == std::string::npos) {
    bench->setup_error = fmt::format("calibrate exit {}: {}", rc, text);
    return nullptr;
  }
  return json::parse(text.substr(brace), nullptr, false);
}

class ReportSim : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    bench = new Bench;
    bench->mock = start_mock_device(bench->dir, {}, "mock.log");
    bench->calibd = start_calibd_with(bench->dir, {});
    auto serials = wait_devices(bench->dir, 1);
    if (serials.size() != 1) {
      bench->setup_error = "no device: " + bench->calibd->output();
      return;
    }
    bench->serial = serials[0];
    const json a = calibrate(false, "calibrate-1.out");
    if (a.is_null()) return;
    const json b = calibrate(true, "calibrate-2.out");
    if (b.is_null()) return;
    bench->first = a["session"];
    bench->second = b["session"];
    bench->result = b["devices"][0]["result"];
    bench->html = bench->dir / "report.html";
  }
  static void TearDownTestSuite() {
    delete bench;
    bench = nullptr;
  }
  void SetUp() override { ASSERT_TRUE(bench->setup_error.empty()) << bench->setup_error; }
};

// The numbers of the result as the page prints them ({:.8g}).
std::vector<std::string> fitted_numbers(const json& r) {
  std::vector<std::string> out;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) out.push_back(fmt::format("{:.8g}", r["matrix"][i][j].get<double>()));
    out.push_back(fmt::format("{:.8g}", r["bias"][i].get<double>()));
  }
  return out;
}

std::string chromium_binary() {
  for (const char* p : {"/usr/bin/chromium", "/usr/bin/chromium-browser"}) {
    if (::access(p, X_OK) == 0) return p;
  }
  return "";
}

// Chromium, headless, on the report; its output (stdout and stderr) and exit status.
std::pair<int, std::string> chromium(const std::string& binary, std::vector<std::string> mode,
                                     const std::string& out_name) {
  std::vector<std::string> args = {
      binary, "--headless", "--no-sandbox", "--disable-gpu", "--user-data-dir=" + (bench->dir / "chromium-profile"),
      // file:// only: nothing in the background may reach the network
      "--disable-background-networking", "--disable-component-update", "--no-first-run", "--disable-sync"};
  args.insert(args.end(), mode.begin(), mode.end());
  args.push_back("file://" + bench->html);
  Process p(args, bench->dir / out_name);
  const int rc = p.wait(120);
  return {rc, p.output()};
}

std::uint32_t be32(const std::string& s, std::size_t at) {
  return (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at])) << 24) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 1])) << 16) |
         (static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 2])) << 8) |
         static_cast<std::uint32_t>(static_cast<unsigned char>(s[at + 3]));
}

TEST_F(ReportSim, ReportIsOneSelfContainedPageWithTheResultAndTheWrite) {
  auto [rc, out] =
      run_calibctl(bench->dir, {"report", "--socket", sock(), bench->second, "--html", bench->html}, 30, "report.out");
  ASSERT_EQ(rc, 0) << out;
  const std::string html = read_file(bench->html);
  ASSERT_FALSE(html.empty());
  for (const char* external : {"http:", "https:", "<script", "src=", "href=", "url(", "@import", "<link", "<img"}) {
    EXPECT_EQ(html.find(external), std::string::npos) << external;
  }
  for (const auto& n : fitted_numbers(bench->result)) EXPECT_NE(html.find(n), std::string::npos) << n;
  EXPECT_NE(html.find("ACCEPTED"), std::string::npos);
  EXPECT_NE(html.find("9.8062 m/s² — given by the operator"), std::string::npos);
  EXPECT_NE(html.find("uid " + std::to_string(::getuid())), std::string::npos);
  EXPECT_NE(html.find("calibd 0.1.0"), std::string::npos);
  EXPECT_NE(html.find("<td>none</td><td>1</td>"), std::string::npos) << "flash: no generation before, 1 after";
  EXPECT_NE(html.find("2 sessions of this device"), std::string::npos) << "drift over the two sessions";
  EXPECT_NE(html.find("stillness while collecting"), std::string::npos) << "the stored stillness trace";
  EXPECT_NE(html.find("equal-area projection"), std::string::npos);
}

TEST_F(ReportSim, HeadlessChromiumRendersTheReport) {
  const std::string binary = chromium_binary();
  if (binary.empty()) {
    GTEST_SKIP() << "chromium is not installed (Debian package chromium, tools/install-deps.sh): the report was not "
                    "rendered";
  }
  if (!std::filesystem::exists(bench->html)) {
    auto [rc, out] = run_calibctl(bench->dir, {"report", "--socket", sock(), bench->second, "--html", bench->html}, 30,
                                  "report-for-chromium.out");
    ASSERT_EQ(rc, 0) << out;
  }
  const std::string png = bench->dir / "report.png";
  auto [src, sout] = chromium(binary, {"--screenshot=" + png, "--window-size=1200,2000"}, "screenshot.out");
  ASSERT_EQ(src, 0) << sout;
  const std::string image = read_file(png);
  // A PNG of 1200×2000; one colour would compress to a few kB, the page with its tables and
  // plots does not.
  ASSERT_GT(image.size(), 24U);
  EXPECT_EQ(image.substr(1, 3), "PNG");
  EXPECT_EQ(be32(image, 16), 1200U);
  EXPECT_EQ(be32(image, 20), 2000U);
  EXPECT_GT(image.size(), 40000U) << "the screenshot looks blank";

  auto [drc, dom] = chromium(binary, {"--dump-dom"}, "dom.out");
  ASSERT_EQ(drc, 0) << dom;
  EXPECT_NE(dom.find("<svg"), std::string::npos);
  EXPECT_NE(dom.find("ACCEPTED"), std::string::npos);
  for (const auto& n : fitted_numbers(bench->result)) EXPECT_NE(dom.find(n), std::string::npos) << n;
}

TEST_F(ReportSim, HistoryListsBothSessionsAndTheFlashWrite) {
  auto [rc, out] =
      run_calibctl(bench->dir, {"history", "--socket", sock(), bench->serial, "--json"}, 20, "history.out");
  ASSERT_EQ(rc, 0) << out;
  const json h = json::parse(out.substr(out.find('{')));
  ASSERT_EQ(h["sessions"].size(), 2U) << h.dump();
  EXPECT_EQ(h["sessions"][0]["session"], bench->first);
  EXPECT_EQ(h["sessions"][1]["session"], bench->second);
  EXPECT_EQ(h["sessions"][1]["outcome"]["generation"], 1);
  ASSERT_EQ(h["flash_writes"].size(), 1U);
  EXPECT_EQ(h["flash_writes"][0]["session"], bench->second);
  EXPECT_TRUE(h["flash_writes"][0]["old_generation"].is_null());
  EXPECT_EQ(h["flash_writes"][0]["new_generation"], 1);

  auto [trc, table] = run_calibctl(bench->dir, {"history", "--socket", sock(), bench->serial}, 20, "history.txt");
  ASSERT_EQ(trc, 0) << table;
  EXPECT_NE(table.find("2 session(s), 1 flash write(s)"), std::string::npos) << table;
  EXPECT_NE(table.find(bench->first), std::string::npos);
  auto [nrc, nout] = run_calibctl(bench->dir, {"history", "--socket", sock(), "NO-SUCH"}, 20, "history-none.out");
  EXPECT_EQ(nrc, 1) << nout;
  EXPECT_NE(nout.find("no such device: NO-SUCH"), std::string::npos) << nout;
}

TEST_F(ReportSim, ExportsCarryTheParameters) {
  auto [krc, kalibr] =
      run_calibctl(bench->dir, {"export", "--socket", sock(), bench->second, "--format", "kalibr"}, 20, "kalibr.out");
  ASSERT_EQ(krc, 0) << kalibr;
  EXPECT_NE(kalibr.find("model: scale-misalignment"), std::string::npos) << kalibr;
  EXPECT_NE(kalibr.find("nominal sensitivity of the device"), std::string::npos) << kalibr;

  auto [crc, csv] =
      run_calibctl(bench->dir, {"export", "--socket", sock(), bench->second, "--format", "csv"}, 20, "csv.out");
  ASSERT_EQ(crc, 0) << csv;
  EXPECT_NE(csv.find(",K00,K01,K02,"), std::string::npos) << csv;
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 7) << csv;  // header + six windows
  EXPECT_NE(csv.find(fmt::format(",{},", bench->result["matrix"][1][1].dump())), std::string::npos) << csv;

  auto [yrc, yaml] =
      run_calibctl(bench->dir, {"export", "--socket", sock(), bench->second, "--format", "yaml"}, 20, "yaml.out");
  ASSERT_EQ(yrc, 0) << yaml;
  EXPECT_EQ(yaml.find("\"type\": \"progress\""), std::string::npos);
  EXPECT_NE(yaml.find("\"type\": \"pose_done\""), std::string::npos) << yaml;
  EXPECT_NE(yaml.find("\"progress_events_omitted\""), std::string::npos);

  // The raw samples of the six windows: as many rows as the windows have samples.
  Varlink v(sock());
  const json js = v.call("io.calibd.Export", {{"session", bench->second}, {"format", "json"}});
  const json doc = json::parse(js["parameters"]["content"].get<std::string>());
  long samples_n = 0;
  for (const auto& p : doc["poses"]) samples_n += p["devices"][bench->serial]["n"].get<long>();
  auto [src, raw] =
      run_calibctl(bench->dir, {"export", "--socket", sock(), bench->second, "--format", "samples"}, 20, "samples.out");
  ASSERT_EQ(src, 0) << raw;
  EXPECT_TRUE(raw.starts_with("session,serial,pose,t_us,x,y,z,temp_c\n")) << raw.substr(0, 200);
  EXPECT_EQ(std::count(raw.begin(), raw.end(), '\n'), samples_n + 1);
}

TEST_F(ReportSim, ResolveRefitsTheStoredWindows) {
  auto [rc, out] = run_calibctl(
      bench->dir,
      {"resolve", "--socket", sock(), bench->second, "--model", "m12", "--method", "six-position", "--format", "json"},
      60, "resolve-same.out");
  ASSERT_EQ(rc, 0) << out;
  const json same = json::parse(out.substr(out.find('{')));
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double want = bench->result["matrix"][i][j].get<double>();
      EXPECT_NEAR(same["matrix"][i][j].get<double>(), want, 1e-9 * std::abs(want) + 1e-15) << i << j;
    }
    EXPECT_NEAR(same["bias"][i].get<double>(), bench->result["bias"][i].get<double>(), 1e-6) << i;
  }
  EXPECT_EQ(same["input"], "session:" + bench->second);

  auto [mrc, m6] =
      run_calibctl(bench->dir, {"resolve", "--socket", sock(), bench->second, "--model", "m6", "--method", "known"}, 60,
                   "resolve-m6.out");
  // The mock's axes are not orthogonal, so m6 may be rejected (exit 1); either way it is a
  // diagonal-K fit printed like `calibctl solve`.
  EXPECT_TRUE(mrc == 0 || mrc == 1) << m6;
  EXPECT_NE(m6.find("model m6  method known"), std::string::npos) << m6;
  EXPECT_NE(m6.find("verdict: "), std::string::npos) << m6;
  EXPECT_NE(m6.find("K11"), std::string::npos) << m6;
  EXPECT_EQ(m6.find("K10"), std::string::npos) << m6;

  auto [urc, usage] =
      run_calibctl(bench->dir, {"resolve", "--socket", sock(), bench->second, "--model", "m12", "--method", "autocal"},
                   20, "resolve-bad.out");
  EXPECT_EQ(urc, 2) << usage;
  EXPECT_NE(usage.find("autocal cannot solve m12"), std::string::npos) << usage;
}

}  // namespace
