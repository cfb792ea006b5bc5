// SPDX-License-Identifier: MIT
// Sim tests of the real mock_device binary: start-up time, device info and sample stream
// over the pty (speaking only the wire spec), rig moves, garbage and hang-up robustness,
// the calibration write path with calibrated output, fixture mode, and record/replay.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <filesystem>
#include <random>
#include <set>
#include <thread>

#include "mock_harness.hpp"
#include "test_paths.hpp"

namespace calib::mock::test {
namespace {

using namespace std::chrono_literals;
using proto::MsgType;

Eigen::Vector3d to_mps2(const nlohmann::json& truth, const std::array<std::int32_t, 3>& u) {
  Eigen::Vector3d out = Eigen::Vector3d::Zero();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) {
      out[r] += truth["matrix"][r][c].get<double>() * (u[static_cast<std::size_t>(c)] - truth["bias"][c].get<double>());
    }
  }
  return out;
}

Eigen::Vector3d mean_mps2(const nlohmann::json& truth, const std::vector<proto::Sample>& s) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const auto& x : s) sum += to_mps2(truth, x.accel);
  return sum / static_cast<double>(s.size());
}

void expect_contiguous(const std::vector<proto::Sample>& s, std::uint64_t period_us) {
  for (std::size_t i = 1; i < s.size(); ++i) {
    ASSERT_EQ(s[i].seq, s[i - 1].seq + 1) << "at " << i;
    ASSERT_GT(s[i].t_us, s[i - 1].t_us) << "at " << i;
    ASSERT_NEAR(static_cast<double>(s[i].t_us - s[i - 1].t_us), static_cast<double>(period_us), 1.0);
  }
}

// STREAM_STOP then STREAM_START: every sample after the second ACK was taken after it
// (replies and samples leave the device in order), however far behind the reader is.
void restart_stream(PtyClient& pty) {
  ASSERT_EQ(pty.request(MsgType::kStreamStop)->header.type, MsgType::kAck);
  ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
}

std::unique_ptr<MockProcess> start(const TempDir& dir, std::vector<std::string> extra = {}) {
  std::vector<std::string> args = {"--pty",  dir / "imu0", "--rig",       dir / "rig.sock",
                                   "--seed", "7",          "--truth-out", dir / "truth.json"};
  args.insert(args.end(), extra.begin(), extra.end());
  auto p = std::make_unique<MockProcess>(args);
  EXPECT_TRUE(p->wait_ready(5s));
  return p;
}

TEST(MockDeviceSim, UpWithinOneSecondAndAnswersGetInfo) {
  TempDir dir;
  const auto t0 = std::chrono::steady_clock::now();
  MockProcess proc(
      {"--pty", dir / "imu0", "--rig", dir / "rig.sock", "--seed", "7", "--truth-out", dir / "truth.json"});
  bool up = false;
  while (std::chrono::steady_clock::now() - t0 < 1s) {
    if (std::filesystem::exists(dir / "imu0") && std::filesystem::exists(dir / "rig.sock") &&
        std::filesystem::exists(dir / "truth.json")) {
      up = true;
      break;
    }
    std::this_thread::sleep_for(5ms);
  }
  ASSERT_TRUE(up) << "mock_device not up within 1 s";
  PtyClient pty(dir / "imu0");
  ASSERT_TRUE(pty.ok());
  auto reply = pty.request(MsgType::kGetInfo);
  ASSERT_TRUE(reply);
  ASSERT_EQ(reply->header.type, MsgType::kInfo);
  auto info = proto::parse_info(reply->payload);
  ASSERT_TRUE(info) << info.error().message;
  const auto truth = read_json(dir.path() / "truth.json");
  EXPECT_EQ(info->serial, truth["serial"].get<std::string>());
  EXPECT_EQ(info->range_g, 16);
  EXPECT_FLOAT_EQ(info->counts_per_g, 2048.0F);
  EXPECT_EQ(info->flash_slots, 2);
  EXPECT_EQ(proc.stop(), 0);
  EXPECT_FALSE(std::filesystem::exists(std::filesystem::symlink_status(dir / "imu0"))) << "pty link left behind";
}

TEST(MockDeviceSim, StreamsContiguousSamplesAtTheRequestedRate) {
  TempDir dir;
  auto proc = start(dir);
  PtyClient pty(dir / "imu0");
  proto::PayloadBuffer buf{};
  const std::size_t n = proto::encode_u32(1000, buf);
  auto ack = pty.request(MsgType::kSetRate, std::span(buf.data(), n));
  ASSERT_TRUE(ack);
  ASSERT_EQ(ack->header.type, MsgType::kAck);
  ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
  const auto samples = pty.collect_samples(600, 3s);
  ASSERT_GE(samples.size(), 600U);
  expect_contiguous(samples, 1000);
  // Still on +z: a ≈ (0, 0, g) through the true parameters.
  const auto truth = read_json(dir.path() / "truth.json");
  const Eigen::Vector3d a = mean_mps2(truth, samples);
  EXPECT_NEAR(a.x(), 0.0, 0.02);
  EXPECT_NEAR(a.y(), 0.0, 0.02);
  EXPECT_NEAR(a.z(), 9.80665, 0.02);
  ASSERT_EQ(pty.request(MsgType::kStreamStop)->header.type, MsgType::kAck);
}

TEST(MockDeviceSim, EightKilohertzIsBatchedAndPacedByTheClock) {
  TempDir dir;
  auto proc = start(dir, {"--rate", "8000"});
  PtyClient pty(dir / "imu0");
  ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
  std::vector<int> batches;
  const auto t0 = std::chrono::steady_clock::now();
  const auto samples = pty.collect_samples(8000, 4s, &batches);
  const double elapsed_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_GE(samples.size(), 8000U);
  expect_contiguous(samples, 125);
  for (int b : batches) {
    EXPECT_GE(b, 16);
    EXPECT_LE(b, 40);
  }
  // Device time and wall time agree (no drift beyond scheduling jitter).
  const double device_s = static_cast<double>(samples.back().t_us - samples.front().t_us) * 1e-6;
  EXPECT_NEAR(device_s, 1.0, 0.01);
  EXPECT_LT(elapsed_s, 2.0);
  EXPECT_GT(elapsed_s, 0.9);
}

TEST(MockDeviceSim, SameSeedGivesTheSameTruthAndSampleStream) {
  std::vector<std::vector<proto::Sample>> runs;
  std::vector<nlohmann::json> truths;
  for (int run = 0; run < 2; ++run) {
    TempDir dir;
    auto proc = start(dir, {"--rate", "1000"});
    PtyClient pty(dir / "imu0");
    ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
    runs.push_back(pty.collect_samples(500, 3s));
    truths.push_back(read_json(dir.path() / "truth.json"));
    ASSERT_EQ(runs.back().size(), 500U);
  }
  EXPECT_EQ(truths[0], truths[1]);
  for (std::size_t i = 0; i < 500; ++i) {
    ASSERT_EQ(runs[0][i].accel, runs[1][i].accel) << "sample " << i;
    ASSERT_EQ(runs[0][i].seq, runs[1][i].seq);
  }
  TempDir other;
  MockProcess p({"--pty", other / "imu0", "--seed", "8", "--truth-out", other / "truth.json"});
  ASSERT_TRUE(p.wait_ready(5s));
  EXPECT_NE(read_json(other.path() / "truth.json")["bias"], truths[0]["bias"]);
}

TEST(MockDeviceSim, RigMoveMakesGravityFollow) {
  TempDir dir;
  auto proc = start(dir, {"--rate", "200"});
  PtyClient pty(dir / "imu0");
  const auto truth = read_json(dir.path() / "truth.json");
  ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
  const auto rig = dir / "rig.sock";
  auto r = rig_request(rig, {{"cmd", "move"}, {"pose", "-x"}, {"duration_s", 0.5}});
  ASSERT_TRUE(r["ok"].get<bool>()) << r.dump();
  EXPECT_FALSE(r["settled"].get<bool>());
  const auto during = pty.collect_samples(80, 2s);
  double max_dev = 0.0;
  for (const auto& s : during) max_dev = std::max(max_dev, std::abs(to_mps2(truth, s.accel).norm() - 9.80665));
  EXPECT_GT(max_dev, 0.1) << "a move must show motion acceleration";
  for (int i = 0; i < 100 && !rig_request(rig, {{"cmd", "status"}})["settled"].get<bool>(); ++i) {
    std::this_thread::sleep_for(20ms);
  }
  ASSERT_TRUE(rig_request(rig, {{"cmd", "status"}})["settled"].get<bool>());
  restart_stream(pty);  // only samples taken after the move settled
  const Eigen::Vector3d a = mean_mps2(truth, pty.collect_samples(100, 2s));
  EXPECT_NEAR(a.x(), -9.80665, 0.03);
  EXPECT_NEAR(a.y(), 0.0, 0.03);
  EXPECT_NEAR(a.z(), 0.0, 0.03);

  auto g = rig_request(rig, {{"cmd", "move"}, {"gravity", {0.0, 1.0, 1.0}}, {"duration_s", 0.0}});
  ASSERT_TRUE(g["ok"].get<bool>());
  restart_stream(pty);
  const Eigen::Vector3d b = mean_mps2(truth, pty.collect_samples(100, 2s));
  EXPECT_NEAR(b.y(), 9.80665 / std::sqrt(2.0), 0.03);
  EXPECT_NEAR(b.z(), 9.80665 / std::sqrt(2.0), 0.03);
  EXPECT_FALSE(rig_request(rig, {{"cmd", "move"}, {"pose", "up"}})["ok"].get<bool>());
  EXPECT_FALSE(rig_request(rig, {{"cmd", "fly"}})["ok"].get<bool>());
}

TEST(MockDeviceSim, GarbageAndUnknownRequestsGetNaksNeverACrash) {
  TempDir dir;
  auto proc = start(dir);
  PtyClient pty(dir / "imu0");
  std::mt19937 rng(3);
  std::vector<std::uint8_t> junk(20000);
  for (auto& b : junk) b = static_cast<std::uint8_t>(rng());
  junk.push_back(0x00);  // a host ends garbage with a delimiter (wire spec: resync on 0x00)
  pty.send_raw(junk);
  pty.send(MsgType::kSamples, 9);  // a device→host type sent to the device
  auto nak = pty.recv(2s, [](const Frame& f) { return f.header.type == MsgType::kNak && f.header.seq == 9; });
  ASSERT_TRUE(nak);
  EXPECT_EQ(proto::parse_nak(nak->payload)->code, proto::NakCode::kUnknownType);
  const std::uint8_t extra[3] = {1, 2, 3};
  auto bad_len = pty.request(MsgType::kGetInfo, extra);
  ASSERT_TRUE(bad_len);
  EXPECT_EQ(proto::parse_nak(bad_len->payload)->code, proto::NakCode::kBadLength);
  proto::PayloadBuffer buf{};
  const std::size_t n = proto::encode_u32(123, buf);
  auto bad_rate = pty.request(MsgType::kSetRate, std::span(buf.data(), n));
  EXPECT_EQ(proto::parse_nak(bad_rate->payload)->code, proto::NakCode::kBadValue);
  EXPECT_EQ(pty.request(MsgType::kGetInfo)->header.type, MsgType::kInfo);
  EXPECT_FALSE(proc->wait_exit(10ms).has_value());
}

TEST(MockDeviceSim, SurvivesTheHostHangingUpAndReopening) {
  TempDir dir;
  auto proc = start(dir);
  {
    PtyClient pty(dir / "imu0");
    ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
    pty.collect_samples(10, 1s);
  }
  std::this_thread::sleep_for(200ms);
  EXPECT_FALSE(proc->wait_exit(10ms).has_value()) << "mock died when the host hung up";
  PtyClient again(dir / "imu0");
  ASSERT_TRUE(again.ok());
  auto info = again.request(MsgType::kGetInfo);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->header.type, MsgType::kInfo);
  EXPECT_GE(again.collect_samples(10, 1s).size(), 10U) << "stream continues for the new host";
}

cal_record test_record(std::uint32_t gen, const nlohmann::json& truth) {
  cal_record r{};
  r.generation = gen;
  r.model_id = CAL_MODEL_M12;
  for (int i = 0; i < 9; ++i) r.matrix[i] = truth["matrix"][i / 3][i % 3].get<float>();
  for (int i = 0; i < 3; ++i) r.bias[i] = truth["bias"][i].get<float>();
  r.ref_temp_c = 25.0F;
  r.g_mps2 = 9.80665F;
  r.calibrated_unix_s = 1'700'000'000ULL;
  return r;
}

TEST(MockDeviceSim, StageCommitConfirmThenCalibratedOutputAndReboot) {
  TempDir dir;
  auto proc = start(dir, {"--flash", dir / "flash.bin", "--stats-out", dir / "stats.json"});
  PtyClient pty(dir / "imu0");
  const auto truth = read_json(dir.path() / "truth.json");
  auto empty = proto::parse_cal_info(pty.request(MsgType::kCalRead)->payload);
  ASSERT_TRUE(empty);
  EXPECT_FALSE(empty->has_record);
  EXPECT_EQ(proto::parse_nak(pty.request(MsgType::kCalReadStaged)->payload)->code, proto::NakCode::kNoStaged);

  proto::PayloadBuffer buf{};
  const cal_record rec = test_record(1, truth);
  std::size_t n = proto::encode_cal_record(rec, buf);
  ASSERT_EQ(pty.request(MsgType::kCalStage, std::span(buf.data(), n))->header.type, MsgType::kAck);
  auto staged = proto::parse_cal_info(pty.request(MsgType::kCalReadStaged)->payload);
  ASSERT_TRUE(staged);
  EXPECT_EQ(staged->generation, 1U);
  n = proto::encode_u32(2, buf);
  EXPECT_EQ(proto::parse_nak(pty.request(MsgType::kCalCommit, std::span(buf.data(), n))->payload)->code,
            proto::NakCode::kGenerationMismatch);
  n = proto::encode_u32(1, buf);
  auto committed = pty.request(MsgType::kCalCommit, std::span(buf.data(), n));
  ASSERT_EQ(committed->header.type, MsgType::kCalInfo);
  EXPECT_EQ(proto::parse_cal_info(committed->payload)->generation, 1U);
  auto confirmed = pty.request(MsgType::kCalConfirm, std::span(buf.data(), n));
  ASSERT_EQ(confirmed->header.type, MsgType::kCalInfo);

  n = proto::encode_output_mode(proto::OutputMode::kCalibrated, buf);
  ASSERT_EQ(pty.request(MsgType::kSetOutputMode, std::span(buf.data(), n))->header.type, MsgType::kAck);
  ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
  const auto cal = pty.collect_samples(100, 3s);
  ASSERT_EQ(cal.size(), 100U);
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : cal) {
    EXPECT_TRUE(s.flags & proto::kSampleCalibrated);
    mean += Eigen::Vector3d(s.accel[0], s.accel[1], s.accel[2]) * 1e-6 / 100.0;
  }
  EXPECT_NEAR(mean.z(), 9.80665, 0.02) << "device-side calibration with the true parameters";
  EXPECT_NEAR(mean.x(), 0.0, 0.02);

  ASSERT_EQ(pty.request(MsgType::kReboot)->header.type, MsgType::kAck);
  auto after = proto::parse_cal_info(pty.request(MsgType::kCalRead)->payload);
  ASSERT_TRUE(after && after->has_record);
  EXPECT_EQ(after->generation, 1U);
  std::this_thread::sleep_for(1100ms);
  const auto stats = read_json(dir.path() / "stats.json");
  EXPECT_GT(stats["flash_ops_last_update"].get<int>(), 2);
  EXPECT_GE(stats["samples_sent"].get<int>(), 100);
  proc->stop();

  // The record survives a restart of the process (flash file).
  auto proc2 = start(dir, {"--flash", dir / "flash.bin"});
  PtyClient pty2(dir / "imu0");
  auto reloaded = proto::parse_cal_info(pty2.request(MsgType::kCalRead)->payload);
  ASSERT_TRUE(reloaded && reloaded->has_record);
  EXPECT_EQ(reloaded->generation, 1U);
}

TEST(MockDeviceSim, NakWritesRefusesStageAndCommit) {
  TempDir dir;
  auto proc = start(dir, {"--nak-writes"});
  PtyClient pty(dir / "imu0");
  proto::PayloadBuffer buf{};
  const std::size_t n = proto::encode_cal_record(test_record(1, read_json(dir.path() / "truth.json")), buf);
  auto r = pty.request(MsgType::kCalStage, std::span(buf.data(), n));
  ASSERT_EQ(r->header.type, MsgType::kNak);
  EXPECT_EQ(proto::parse_nak(r->payload)->code, proto::NakCode::kWriteRefused);
}

// Commits generation 2 over generation 1 in a mock that loses power at flash op N.
TEST(MockDeviceSim, PowerCutAtEveryFlashOpOfTheRealBinary) {
  TempDir dir;
  const std::string prior = dir / "prior.bin";
  const nlohmann::json truth = [&] {
    auto p = start(dir, {"--flash", prior});
    PtyClient pty(dir / "imu0");
    const auto t = read_json(dir.path() / "truth.json");
    proto::PayloadBuffer buf{};
    std::size_t n = proto::encode_cal_record(test_record(1, t), buf);
    EXPECT_EQ(pty.request(MsgType::kCalStage, std::span(buf.data(), n))->header.type, MsgType::kAck);
    n = proto::encode_u32(1, buf);
    EXPECT_EQ(pty.request(MsgType::kCalCommit, std::span(buf.data(), n))->header.type, MsgType::kCalInfo);
    return t;
  }();
  const cal_record old_rec = test_record(1, truth);
  cal_record new_rec = test_record(2, truth);
  new_rec.bias[0] += 5.0F;

  auto commit_new = [&](PtyClient& pty, std::chrono::milliseconds timeout) {
    proto::PayloadBuffer buf{};
    std::size_t n = proto::encode_cal_record(new_rec, buf);
    EXPECT_EQ(pty.request(MsgType::kCalStage, std::span(buf.data(), n))->header.type, MsgType::kAck);
    n = proto::encode_u32(2, buf);
    return pty.request(MsgType::kCalCommit, std::span(buf.data(), n), timeout);
  };
  // Dry run: how many flash operations does the update take?
  std::filesystem::copy_file(prior, dir / "dry.bin");
  int ops = 0;
  {
    auto p = start(dir, {"--flash", dir / "dry.bin", "--stats-out", dir / "stats.json"});
    PtyClient pty(dir / "imu0");
    ASSERT_EQ(commit_new(pty, 2s)->header.type, MsgType::kCalInfo);
    std::this_thread::sleep_for(50ms);
    ops = read_json(dir.path() / "stats.json")["flash_ops_last_update"].get<int>();
  }
  ASSERT_GE(ops, 3);
  for (const char* torn : {"none", "one-bit", "all-but-one-bit"}) {
    for (int op = 1; op <= ops + 1; ++op) {
      SCOPED_TRACE(std::string("torn=") + torn + " op=" + std::to_string(op));
      const std::string flash = dir / "cut.bin";
      std::filesystem::copy_file(prior, flash, std::filesystem::copy_options::overwrite_existing);
      {
        auto p = start(dir, {"--flash", flash, "--power-cut-at-op", std::to_string(op), "--torn", torn});
        PtyClient pty(dir / "imu0");
        auto reply = commit_new(pty, op <= ops ? 300ms : 2s);
        if (op <= ops) {
          EXPECT_FALSE(reply) << "no reply expected from a device losing power";
          EXPECT_EQ(p->wait_exit(2s), 75);
        } else {
          ASSERT_TRUE(reply);
          EXPECT_EQ(reply->header.type, MsgType::kCalInfo);
        }
      }
      auto p = start(dir, {"--flash", flash});
      PtyClient pty(dir / "imu0");
      auto info = proto::parse_cal_info(pty.request(MsgType::kCalRead)->payload);
      ASSERT_TRUE(info);
      ASSERT_TRUE(info->has_record) << "lost every record";
      std::array<std::uint8_t, CAL_RECORD_SIZE> got{}, want_old{}, want_new{};
      cal_record_serialize(&info->record, got.data());
      cal_record_serialize(&old_rec, want_old.data());
      cal_record_serialize(&new_rec, want_new.data());
      EXPECT_TRUE(got == want_old || got == want_new) << "mixed record";
      if (op > ops) {
        EXPECT_EQ(got, want_new);
      }
      if (op < ops) {
        EXPECT_EQ(got, want_old) << "new record valid before its marker";
      }
    }
  }
}

TEST(MockDeviceSim, FixtureModeGivesEachDeviceItsOwnTruthPtyAndMounting) {
  TempDir dir;
  MockProcess proc({"--fixture", "3", "--pty", dir / "imu", "--rig", dir / "rig.sock", "--seed", "11", "--truth-out",
                    dir / "truth.json", "--flash", dir / "flash"});
  ASSERT_TRUE(proc.wait_ready(5s));
  const auto truth = read_json(dir.path() / "truth.json");
  ASSERT_TRUE(truth.is_array());
  ASSERT_EQ(truth.size(), 3U);
  ASSERT_TRUE(rig_request(dir / "rig.sock", {{"cmd", "move"}, {"pose", "+y"}, {"duration_s", 0.0}})["ok"]);
  std::set<std::string> serials;
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(std::filesystem::exists(dir / ("flash" + std::to_string(i))));
    PtyClient pty(dir / ("imu" + std::to_string(i)));
    auto info = proto::parse_info(pty.request(MsgType::kGetInfo)->payload);
    ASSERT_TRUE(info);
    EXPECT_EQ(info->serial, truth[i]["serial"].get<std::string>());
    serials.insert(info->serial);
    ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
    const Eigen::Vector3d a = mean_mps2(truth[i], pty.collect_samples(100, 3s));
    Eigen::Matrix3d m;
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 3; ++c) m(r, c) = truth[i]["mounting"][r][c].get<double>();
    const Eigen::Vector3d expected = m.transpose() * Eigen::Vector3d(0, 9.80665, 0);
    EXPECT_LT((a - expected).norm(), 0.04) << "device " << i;
    EXPECT_GT((a - Eigen::Vector3d(0, 9.80665, 0)).norm(), 0.01) << "mounting rotation should matter";
  }
  EXPECT_EQ(serials.size(), 3U);
}

TEST(MockDeviceSim, RecordedSessionReplaysToANewHost) {
  TempDir dir;
  std::vector<std::uint8_t> info_payload;
  {
    auto p = start(dir, {"--record", dir / "session.log", "--scenario", "sim test"});
    PtyClient pty(dir / "imu0");
    auto info = pty.request(MsgType::kGetInfo);
    ASSERT_TRUE(info);
    info_payload = info->payload;
    ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
    ASSERT_EQ(pty.collect_samples(50, 2s).size(), 50U);
  }
  MockProcess replay({"--replay", dir / "session.log", "--pty", dir / "replay0"});
  ASSERT_TRUE(replay.wait_ready(5s));
  PtyClient pty(dir / "replay0");
  // The replayed device answers once the host has sent as many bytes as the recorded one.
  pty.send(MsgType::kGetInfo, 100);
  auto info = pty.recv(2s, [](const Frame& f) { return f.header.type == MsgType::kInfo; });
  ASSERT_TRUE(info);
  EXPECT_EQ(info->payload, info_payload);
  pty.send(MsgType::kStreamStart, 101);
  const auto samples = pty.collect_samples(50, 3s);
  ASSERT_GE(samples.size(), 50U);
  expect_contiguous(samples, 10000);
}

TEST(MockDeviceSim, GyroAndTemperatureChannelsAtEightKilohertz) {
  TempDir dir;
  auto proc =
      start(dir, {"--rate", "8000", "--gyro", "--temperature", "--temp-start-c", "30", "--temp-drift-c-per-min", "60"});
  PtyClient pty(dir / "imu0");
  auto info = proto::parse_info(pty.request(MsgType::kGetInfo)->payload);
  ASSERT_TRUE(info);
  EXPECT_EQ(info->capabilities & (proto::kCapGyro | proto::kCapTemperature), proto::kCapGyro | proto::kCapTemperature);
  const auto truth = read_json(dir.path() / "truth.json");
  EXPECT_TRUE(truth.contains("bias_tc") && truth.contains("scale_tc") && truth.contains("ref_temp_c"));
  ASSERT_EQ(pty.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
  ASSERT_TRUE(rig_request(dir / "rig.sock", {{"cmd", "move"}, {"pose", "+x"}, {"duration_s", 0.5}})["ok"]);
  std::vector<int> batches;
  const auto samples = pty.collect_samples(8000, 4s, &batches);
  ASSERT_GE(samples.size(), 8000U);
  expect_contiguous(samples, 125);
  for (int b : batches) EXPECT_LE(b, 18);
  double max_rate_counts = 0.0;
  for (const auto& x : samples) {
    ASSERT_EQ(x.flags & (proto::kSampleHasGyro | proto::kSampleHasTemp), proto::kSampleHasGyro | proto::kSampleHasTemp);
    EXPECT_GE(x.temp_centi_c, 2995);
    EXPECT_LE(x.temp_centi_c, 3200);  // 1 °C per second of drift
    max_rate_counts = std::max(max_rate_counts, std::hypot(x.gyro[0], x.gyro[1], x.gyro[2]));
  }
  EXPECT_GT(samples.back().temp_centi_c, samples.front().temp_centi_c) << "temperature drifts";
  // 90° in 0.5 s peaks at 1.875·180 °/s = 337 °/s = 5535 counts at 16.4 counts per °/s.
  EXPECT_NEAR(max_rate_counts, 1.875 * 180.0 * 16.4, 300.0);
}

TEST(MockDeviceSim, FaultFlagsHitOnlyTheFaultDevice) {
  TempDir dir;
  MockProcess proc({"--fixture", "2", "--pty", dir / "imu", "--seed", "5", "--rate", "1000", "--fault-device", "1",
                    "--drop-rate", "0.3", "--corrupt-rate", "0.001", "--garbage-rate", "0.2", "--stats-out",
                    dir / "stats.json"});
  ASSERT_TRUE(proc.wait_ready(5s));
  PtyClient good(dir / "imu0");
  PtyClient bad(dir / "imu1");
  // Requests to the faulty device may need retries (replies can be dropped too).
  bool started = false;
  for (int attempt = 0; attempt < 20 && !started; ++attempt) {
    auto r = bad.request(MsgType::kStreamStart, {}, 300ms);
    started = r && r->header.type == MsgType::kAck;
  }
  ASSERT_TRUE(started);
  ASSERT_EQ(good.request(MsgType::kStreamStart)->header.type, MsgType::kAck);
  const auto clean = good.collect_samples(500, 3s);
  ASSERT_GE(clean.size(), 500U);
  expect_contiguous(clean, 1000);
  const auto lossy = bad.collect_samples(300, 3s);
  ASSERT_GE(lossy.size(), 300U);
  int gaps = 0;
  for (std::size_t i = 1; i < lossy.size(); ++i) gaps += lossy[i].seq != lossy[i - 1].seq + 1 ? 1 : 0;
  EXPECT_GT(gaps, 10) << "dropped frames show up as sequence gaps";
  std::this_thread::sleep_for(1100ms);
  const auto stats = read_json(dir.path() / "stats.json");
  const auto& d0 = stats["devices"][0]["faults"];
  const auto& d1 = stats["devices"][1]["faults"];
  EXPECT_EQ(d0["dropped_frames"].get<int>() + d0["corrupted_bytes"].get<int>() + d0["garbage_bursts"].get<int>(), 0);
  EXPECT_GT(d1["dropped_frames"].get<int>(), 0);
  EXPECT_GT(d1["corrupted_bytes"].get<int>(), 0);
  EXPECT_GT(d1["garbage_bursts"].get<int>(), 0);
  EXPECT_EQ(stats["faults_injected"]["dropped_frames"], d1["dropped_frames"]);
}

TEST(MockDeviceSim, CommittedFixtureReplaysTheRecordedDevice) {
  const std::filesystem::path fixtures = std::filesystem::path(calib::test::source_dir()) / "tests/fixtures/mock";
  const auto truth = read_json(fixtures / "session_seed7.truth.json");
  TempDir dir;
  MockProcess replay({"--replay", (fixtures / "session_seed7.log").string(), "--pty", dir / "replay0"});
  ASSERT_TRUE(replay.wait_ready(5s));
  PtyClient pty(dir / "replay0");
  const std::uint8_t delimiter = 0;
  pty.send_raw(std::span(&delimiter, 1));
  pty.send(MsgType::kGetInfo, 1);
  auto info = pty.recv(2s, [](const Frame& f) { return f.header.type == MsgType::kInfo; });
  ASSERT_TRUE(info);
  EXPECT_EQ(proto::parse_info(info->payload)->serial, truth["serial"].get<std::string>());
  pty.send(MsgType::kCalRead, 2);
  ASSERT_TRUE(pty.recv(2s, [](const Frame& f) { return f.header.type == MsgType::kCalInfo; }));
  pty.send(MsgType::kStreamStart, 3);
  const auto samples = pty.collect_samples(240, 5s);
  ASSERT_GE(samples.size(), 200U);
  expect_contiguous(samples, 10000);
  // Recorded scenario: still on +z, then a move to -x.
  const Eigen::Vector3d first = mean_mps2(truth, {samples.begin(), samples.begin() + 50});
  const Eigen::Vector3d last = mean_mps2(truth, {samples.end() - 50, samples.end()});
  EXPECT_NEAR(first.z(), 9.80665, 0.05);
  EXPECT_NEAR(last.x(), -9.80665, 0.05);
}

}  // namespace
}  // namespace calib::mock::test
