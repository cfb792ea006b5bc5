// SPDX-License-Identifier: MIT
// The host-side remainder: device part ∘ host part = the fitted model, with the device part in
// the device's own number format (a MAVLink board's float32 parameters, a WitMotion IMU's
// int16 offset registers), for affine and quadratic/temperature fits; the sample correction
// calibd applies; the JSON record and its store round trip (also across a reopen).
#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>

#include "calib/flash/board_fit.hpp"
#include "calib/flash/calibration_value.hpp"
#include "calib/flash/host_calibration.hpp"
#include "calib/solver/solve.hpp"
#include "calib/store/store.hpp"

using namespace calib;
using calib::drivers::Calibration;

namespace {

constexpr double kHostTestCountsPerG = 16384.0;
constexpr double kHostTestG = 9.80665;

// A fit with misalignment: what neither family can store whole.
Calibration misaligned_fit() {
  Calibration f;
  f.model = "m9";
  const double k = kHostTestG / kHostTestCountsPerG;
  f.matrix = {k * 1.0123, 0, 0, k * 0.0041, k * 0.9876, 0, k * -0.0032, k * 0.0027, k * 1.0049};
  f.bias = {123.4, -87.65, 301.2};
  f.g_mps2 = kHostTestG;
  f.calibrated_unix_s = 1'700'000'000;
  return f;
}

// The m6 part as a MAVLink board holds it: REAL32 scale and offset (m/s²) per axis.
Calibration board_part(const Calibration& fit) {
  const double unit = kHostTestG / kHostTestCountsPerG;
  Calibration d;
  d.model = "m6";
  for (std::size_t i = 0; i < 3; ++i) {
    d.matrix[4 * i] = static_cast<double>(static_cast<float>(fit.matrix[4 * i] / unit)) * unit;
    d.bias[i] = static_cast<double>(static_cast<float>(fit.bias[i] * unit)) / unit;
  }
  d.g_mps2 = kHostTestG;
  return d;
}

// The offsets as a WitMotion IMU holds them: int16 registers of a measured unit, nominal K.
Calibration register_part(const Calibration& fit, double lsb_counts) {
  Calibration d;
  d.model = "m6";
  const double k = kHostTestG / kHostTestCountsPerG;
  d.matrix = {k, 0, 0, 0, k, 0, 0, 0, k};
  for (std::size_t i = 0; i < 3; ++i) d.bias[i] = std::round(fit.bias[i] / lsb_counts) * lsb_counts;
  d.g_mps2 = kHostTestG;
  return d;
}

const std::vector<Eigen::Vector3d>& host_test_inputs() {
  static const std::vector<Eigen::Vector3d> u = {
      {0, 0, 16384}, {16000, -300, 250}, {-16500, 120, -40}, {9000, 9000, -9000}, {1, 2, 3}};
  return u;
}

double worst_difference(const flash::HostCalibration& h, const Calibration& fit, double temp_c) {
  double worst = 0.0;
  for (const auto& u : host_test_inputs()) {
    const Eigen::Vector3d y = h.on_device ? flash::apply_model(*h.on_device, u, temp_c) : u;
    worst = std::max(worst, (flash::apply_host_part(h, y, temp_c) - flash::apply_model(fit, u, temp_c)).norm());
  }
  return worst;
}

struct HostStoreDir {
  std::filesystem::path path;
  HostStoreDir() {
    char tmpl[] = "/tmp/calibd-host-XXXXXX";
    path = mkdtemp(tmpl);
  }
  ~HostStoreDir() { std::filesystem::remove_all(path); }
};

}  // namespace

TEST(HostCalibration, BoardPartThenHostPartIsTheFit) {
  const Calibration fit = misaligned_fit();
  const Calibration d = board_part(fit);
  ASSERT_NE(d.bias, fit.bias);  // float32 rounding moved the offsets
  auto h = flash::make_host_calibration(fit, d, "misalignment", "S-1", 5);
  ASSERT_TRUE(h) << h.error().message;
  EXPECT_LT(worst_difference(*h, fit, 25.0), 1e-9);
  // The board's part alone misses the misalignment by far more than the composition's error.
  const Eigen::Vector3d u(9000, 9000, -9000);
  EXPECT_GT((flash::apply_model(d, u, 25.0) - flash::apply_model(fit, u, 25.0)).norm(), 1e-2);
}

TEST(HostCalibration, AffineRemainderMapsTheDeviceOutputToTheFit) {
  const Calibration fit = misaligned_fit();
  auto h = flash::make_host_calibration(fit, board_part(fit), "misalignment", "", 0);
  ASSERT_TRUE(h);
  const flash::HostRemainder r = flash::host_remainder(*h);
  for (const auto& u : host_test_inputs()) {
    const Eigen::Vector3d y = flash::apply_model(*h->on_device, u, 0.0);
    EXPECT_LT((r.matrix * (y - r.bias) - flash::apply_model(fit, u, 0.0)).norm(), 1e-9);
  }
  // Off the diagonal the remainder carries the misalignment; on it, only the float32 residue.
  EXPECT_NEAR(r.matrix(1, 0), fit.matrix[3] / h->on_device->matrix[0], 1e-12);
  EXPECT_NEAR(r.matrix(0, 0), 1.0, 1e-6);
}

TEST(HostCalibration, RegisterPartThenHostPartIsAQuadraticTemperatureFit) {
  Calibration fit = misaligned_fit();
  fit.model = "m9q+t";
  fit.quadratic = {1.5e-6, -2e-6, 0.8e-6};
  fit.bias_tc = {0.5, -0.25, 1.0};
  fit.scale_tc = {1e-4, -2e-4, 5e-5};
  fit.ref_temp_c = 22.0;
  const Calibration d = register_part(fit, 3.9);  // one register LSB = 3.9 counts
  auto h = flash::make_host_calibration(fit, d, "K, quadratic and temperature terms", "S-2", 7);
  ASSERT_TRUE(h);
  for (double t : {10.0, 22.0, 41.5}) EXPECT_LT(worst_difference(*h, fit, t), 1e-9) << t;
}

TEST(HostCalibration, NothingOnTheDeviceKeepsTheWholeFit) {
  const Calibration fit = misaligned_fit();
  auto h = flash::make_host_calibration(fit, std::nullopt, "everything", "S-3", 9);
  ASSERT_TRUE(h);
  EXPECT_LT(worst_difference(*h, fit, 20.0), 1e-12);
  const flash::HostRemainder r = flash::host_remainder(*h);
  EXPECT_DOUBLE_EQ(r.matrix(1, 0), fit.matrix[3]);
  EXPECT_DOUBLE_EQ(r.bias[2], fit.bias[2]);
}

TEST(HostCalibration, CalibratedSampleIsDevicePartThenHostPartInMicrometresPerSecondSquared) {
  const Calibration fit = misaligned_fit();
  auto h = flash::make_host_calibration(fit, board_part(fit), "misalignment", "", 0);
  ASSERT_TRUE(h);
  drivers::Sample raw;
  raw.seq = 17;
  raw.accel = {250, -400, 16500};
  raw.temp_centi_c = 2550;
  raw.flags = drivers::kSampleHasTemp;
  const drivers::Sample s = flash::host_calibrated_sample(*h, raw);
  EXPECT_EQ(s.seq, 17U);
  EXPECT_NE(s.flags & drivers::kSampleCalibrated, 0);
  const Eigen::Vector3d want = flash::apply_model(fit, Eigen::Vector3d(250, -400, 16500), 25.5) * 1e6;
  for (int i = 0; i < 3; ++i) EXPECT_NEAR(s.accel[static_cast<std::size_t>(i)], want[i], 1.0) << i;
}

TEST(HostCalibration, RefusesADevicePartItCannotInvert) {
  const Calibration fit = misaligned_fit();
  Calibration singular = board_part(fit);
  singular.matrix[8] = 0.0;
  EXPECT_FALSE(flash::make_host_calibration(fit, singular, "", "", 0));
  Calibration quadratic = board_part(fit);
  quadratic.quadratic = {1e-6, 0, 0};
  EXPECT_FALSE(flash::make_host_calibration(fit, quadratic, "", "", 0));
}

TEST(HostCalibration, JsonAndStoreRoundTripSurvivesAReopen) {
  Calibration fit = misaligned_fit();
  fit.model = "m9q";
  fit.quadratic = {1e-6, 2e-6, 3e-6};
  auto h = flash::make_host_calibration(fit, board_part(fit), "misalignment, quadratic terms", "sess-1", 1234);
  ASSERT_TRUE(h);
  const nlohmann::json j = flash::host_calibration_json(*h);
  EXPECT_EQ(j["session"], "sess-1");
  EXPECT_EQ(j["remainder"]["matrix"].size(), 3U);
  auto back = flash::host_calibration_from_json(nlohmann::json::parse(j.dump()));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, *h);

  HostStoreDir dir;
  const std::string db = (dir.path / "calibd.db").string();
  {
    auto st = store::Store::open(db);
    ASSERT_TRUE(st);
    auto none = (*st)->host_calibration("IMU-1");
    ASSERT_TRUE(none);
    EXPECT_FALSE(*none);
    auto older = flash::make_host_calibration(fit, std::nullopt, "everything", "sess-0", 1000);
    ASSERT_TRUE(older);
    ASSERT_TRUE((*st)->put_host_calibration("IMU-1", flash::host_calibration_json(*older)));
    ASSERT_TRUE((*st)->put_host_calibration("IMU-1", j));  // the newer replaces it
  }
  auto st = store::Store::open(db);
  ASSERT_TRUE(st);
  auto row = (*st)->host_calibration("IMU-1");
  ASSERT_TRUE(row);
  ASSERT_TRUE(*row);
  auto stored = flash::host_calibration_from_json(**row);
  ASSERT_TRUE(stored);
  EXPECT_EQ(*stored, *h);
  EXPECT_FALSE(flash::host_calibration_from_json(nlohmann::json{{"since_unix_s", 1}}));
}

TEST(HostCalibration, StoredTermsNameWhatAPlanKeepsOnTheDevice) {
  const Calibration all = flash::probe_model();
  drivers::StoragePlan board;  // MAVLink: diagonal K and b
  board.on_device.matrix = {all.matrix[0], 0, 0, 0, all.matrix[4], 0, 0, 0, all.matrix[8]};
  board.on_device.bias = all.bias;
  EXPECT_EQ(flash::stored_terms(board), "offsets, per-axis scales");
  drivers::StoragePlan registers;  // WitMotion: b only
  registers.on_device.bias = all.bias;
  EXPECT_EQ(flash::stored_terms(registers), "offsets");
  drivers::StoragePlan record;  // calibd-wire: everything
  record.on_device = all;
  record.complete = true;
  EXPECT_EQ(flash::stored_terms(record), "offsets, full matrix, quadratic terms, temperature terms");
  EXPECT_EQ(flash::stored_terms(drivers::StoragePlan{}), "nothing");
}

TEST(HostCalibration, BoardFitReportRoundTripsAndOlderRecordsHaveNone) {
  auto h = flash::make_host_calibration(flash::probe_model(), std::nullopt, "misalignment", "sess-2", 3000);
  ASSERT_TRUE(h);
  nlohmann::json older = flash::host_calibration_json(*h);
  EXPECT_TRUE(older["board_fit"].is_null());
  older.erase("board_fit");  // a record stored before the field existed
  auto read_older = flash::host_calibration_from_json(older);
  ASSERT_TRUE(read_older) << read_older.error().message;
  EXPECT_FALSE(read_older->board_fit);

  h->board_fit = flash::BoardFitReport{"m6", 7.9, 0.55, 0.03, 0.002};
  const nlohmann::json j = flash::host_calibration_json(*h);
  EXPECT_EQ(j["board_fit"]["model"], "m6");
  EXPECT_DOUBLE_EQ(j["board_fit"]["board_only_predicted_error_mg"].get<double>(), 7.9);
  auto back = flash::host_calibration_from_json(nlohmann::json::parse(j.dump()));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_EQ(*back, *h);
  nlohmann::json broken = j;
  broken["board_fit"].erase("with_host_predicted_error_mg");
  EXPECT_FALSE(flash::host_calibration_from_json(broken));
}

TEST(BoardFit, FittedOnlyWhenThePlanNamesAPoorerModelThanTheSessions) {
  drivers::StoragePlan plan;
  plan.board_model = "m6";
  solver::CalibrationResult m9;
  m9.model = solver::Model::kM9;
  EXPECT_EQ(flash::board_fit_model(plan, m9), solver::Model::kM6);
  solver::CalibrationResult m6;
  m6.model = solver::Model::kM6;
  EXPECT_FALSE(flash::board_fit_model(plan, m6));  // the session fit already is the board's
  m6.has_temperature = true;
  EXPECT_EQ(flash::board_fit_model(plan, m6), solver::Model::kM6);  // m6+t: the board has no temperature terms
  plan.complete = true;
  EXPECT_FALSE(flash::board_fit_model(plan, m9));
  plan.complete = false;
  plan.board_model.clear();
  EXPECT_FALSE(flash::board_fit_model(plan, m9));  // the board takes the plan's part

  solver::SolveOptions session;
  session.model = solver::Model::kM9;
  session.method = solver::Method::kMle;
  session.temperature_terms = true;
  const solver::SolveOptions board = flash::board_fit_options(session, solver::Model::kM6);
  EXPECT_EQ(board.model, solver::Model::kM6);
  EXPECT_FALSE(board.temperature_terms);
  EXPECT_FALSE(board.advise_models);
  EXPECT_FALSE(board.compute_lopo);
  EXPECT_EQ(board.method, solver::pair_is_valid(solver::Model::kM6, solver::Method::kMle, false)
                              ? solver::Method::kMle
                              : solver::Method::kAutocal);
}

// What a restore after a restart reads: the archived io.calibd Calibration object comes back
// as the state it was made from, and the store returns the newest archive row of a serial.
TEST(CalibrationArchive, TheNewestArchivedCalibrationReadsBackAsTheStateItWasMadeFrom) {
  drivers::CalibrationState before;
  before.has_calibration = true;
  before.generation = 4;
  before.value = flash::probe_model();
  before.value.model = "m12q+t";
  before.value.quadratic = {1e-6, -2e-6, 3e-6};
  before.value.ref_temp_c = 24.5;
  before.value.bias_tc = {1e-4, 2e-4, 3e-4};
  before.value.scale_tc = {-1e-5, 0, 1e-5};
  before.value.calibrated_unix_s = 1700000000;
  const nlohmann::json j = flash::calibration_json(before);
  auto back = flash::calibration_state_from_json(nlohmann::json::parse(j.dump()));
  ASSERT_TRUE(back) << back.error().message;
  EXPECT_TRUE(back->has_calibration);
  EXPECT_EQ(back->generation, 4U);
  EXPECT_EQ(back->value, before.value);
  auto none = flash::calibration_state_from_json(nullptr);
  ASSERT_TRUE(none);
  EXPECT_FALSE(none->has_calibration);
  nlohmann::json broken = j;
  broken["matrix"][1] = {1.0, "x", 0.0};
  EXPECT_FALSE(flash::calibration_state_from_json(broken));
  broken = j;
  broken.erase("bias");
  EXPECT_FALSE(flash::calibration_state_from_json(broken));

  HostStoreDir dir;
  auto st = store::Store::open((dir.path / "calibd.db").string());
  ASSERT_TRUE(st);
  auto never = (*st)->latest_archived_calibration("IMU-1");
  ASSERT_TRUE(never);
  EXPECT_FALSE(*never);
  drivers::CalibrationState older = before;
  older.generation = 3;
  ASSERT_TRUE((*st)->archive_calibration("", "IMU-1", 1.0, {{"calibration", flash::calibration_json(older)}}));
  ASSERT_TRUE((*st)->archive_calibration("s", "IMU-1", 2.0, {{"calibration", j}, {"location", "parameters"}}));
  ASSERT_TRUE((*st)->archive_calibration("s", "IMU-2", 3.0, {{"calibration", nullptr}}));
  auto newest = (*st)->latest_archived_calibration("IMU-1");
  ASSERT_TRUE(newest);
  ASSERT_TRUE(*newest);
  EXPECT_EQ((**newest)["location"], "parameters");
  auto newest_state = flash::calibration_state_from_json((**newest)["calibration"]);
  ASSERT_TRUE(newest_state);
  EXPECT_EQ(newest_state->generation, 4U);
}
