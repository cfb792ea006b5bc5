// SPDX-License-Identifier: MIT
// calibd-wire device against an in-test protocol peer over a socketpair: probe identity
// through garbage, streaming with contiguous seq, gap counting, ring overruns, the
// calibration write sequence (success, NAK, read-back mismatch), probe timeout and device gone.
#include "calib/drivers/wire_device.hpp"

#include <gtest/gtest.h>
#include <sys/socket.h>

#include <chrono>
#include <thread>
#include <vector>

#include "calibd_wire/cal_compare.hpp"
#include "calibd_wire/cal_write.hpp"
#include "calibd_wire/mailbox.hpp"
#include "calibd_wire/record_mapping.hpp"
#include "fake_wire_peer.hpp"

namespace calib::drivers {
namespace {

using testing::FakeWirePeer;

struct Rig {
  std::unique_ptr<FakeWirePeer> peer;
  Result<std::unique_ptr<Device>> dev = fail(ErrorCode::kInternal, "unset");
  explicit Rig(FakeWirePeer::Options opt, WireOptions wopt = {}) {
    int sv[2];
    if (::socketpair(AF_UNIX, SOCK_STREAM, 0, sv) != 0) return;
    peer = std::make_unique<FakeWirePeer>(sv[1], opt);
    dev = open_wire_device(make_fd_transport(sv[0], "fake"), wopt);
  }
};

std::uint64_t drain_until(SampleRing& ring, std::uint64_t want, std::vector<Sample>& out, int timeout_ms) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  std::array<Sample, 256> buf{};
  while (out.size() < want && std::chrono::steady_clock::now() < deadline) {
    const std::size_t n = ring.pop_bulk(buf);
    out.insert(out.end(), buf.begin(), buf.begin() + static_cast<long>(n));
    if (n == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  return out.size();
}

cal_record sample_record() {
  cal_record r{};
  r.model_id = CAL_MODEL_M9;
  for (int i = 0; i < 9; ++i) r.matrix[i] = (i % 4 == 0) ? 0.0047F : 0.00001F * static_cast<float>(i);
  r.bias[0] = 12.5F;
  r.bias[1] = -3.25F;
  r.bias[2] = 40.0F;
  r.ref_temp_c = 25.0F;
  r.g_mps2 = 9.80665F;
  r.calibrated_unix_s = 1'800'000'000ULL;
  return r;
}

Calibration sample_calibration() {
  return wire::calibration_from_record(sample_record());
}

TEST(WireDevice, ProbeReadsIdentityThroughGarbage) {
  Rig rig({});
  ASSERT_TRUE(rig.dev) << rig.dev.error().message;
  const Identity& id = (*rig.dev)->identity();
  EXPECT_EQ(id.family, "calibd-wire");
  EXPECT_EQ(id.serial, "FAKE-0001");
  EXPECT_EQ(id.vendor, "calibd");
  EXPECT_EQ(id.model, "fake");
  const Capabilities& caps = (*rig.dev)->capabilities();
  EXPECT_TRUE(caps.flash_calibration);
  EXPECT_FALSE(caps.gyro);
  EXPECT_DOUBLE_EQ(caps.counts_per_g, 2048.0);
  EXPECT_EQ(caps.rates_hz, (std::vector<std::uint32_t>{100, 1000, 8000}));
  EXPECT_GE((*rig.dev)->stats().frames_rejected + (*rig.dev)->stats().bytes_discarded, 1U);
}

TEST(WireDevice, StreamsContiguousSamples) {
  Rig rig({});
  ASSERT_TRUE(rig.dev);
  SampleRing ring(4096);
  ASSERT_TRUE((*rig.dev)->start_stream(ring));
  std::vector<Sample> got;
  drain_until(ring, 500, got, 5000);
  ASSERT_TRUE((*rig.dev)->stop_stream());
  ASSERT_GE(got.size(), 500U);
  for (std::size_t i = 1; i < got.size(); ++i) ASSERT_EQ(got[i].seq, got[i - 1].seq + 1);
  EXPECT_EQ(got[7].accel[0], static_cast<std::int32_t>(got[7].seq));
  const StreamStats s = (*rig.dev)->stats();
  EXPECT_EQ(s.sequence_gaps, 0U);
  EXPECT_EQ(s.ring_overruns, 0U);
  EXPECT_GE(s.samples_received, got.size());
}

TEST(WireDevice, CountsSequenceGaps) {
  FakeWirePeer::Options opt;
  opt.skip_every = 100;
  Rig rig(opt);
  ASSERT_TRUE(rig.dev);
  SampleRing ring(4096);
  ASSERT_TRUE((*rig.dev)->start_stream(ring));
  std::vector<Sample> got;
  drain_until(ring, 1000, got, 5000);
  ASSERT_TRUE((*rig.dev)->stop_stream());
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const StreamStats s = (*rig.dev)->stats();
  EXPECT_GE(s.sequence_gaps, 5U);
  EXPECT_EQ(s.sequence_gaps, rig.peer->samples_skipped());
}

TEST(WireDevice, FullRingCountsOverrunsWithoutBlocking) {
  Rig rig({});
  ASSERT_TRUE(rig.dev);
  SampleRing ring(16);  // never drained
  ASSERT_TRUE((*rig.dev)->start_stream(ring));
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  ASSERT_TRUE((*rig.dev)->stop_stream());  // replies still routed while the ring is full
  const StreamStats s = (*rig.dev)->stats();
  EXPECT_GT(s.ring_overruns, 0U);
  EXPECT_EQ(s.samples_received, s.ring_overruns + ring.size());
}

TEST(WireDevice, WriteCalibrationStagesVerifiesCommitsAndConfirms) {
  Rig rig({});
  ASSERT_TRUE(rig.dev);
  auto before = (*rig.dev)->read_calibration();
  ASSERT_TRUE(before);
  EXPECT_FALSE(before->has_calibration);
  auto r = (*rig.dev)->write_calibration(sample_calibration(), 1);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->generation, 1U);
  EXPECT_EQ(rig.peer->active_generation(), 1U);
  Calibration second = sample_calibration();
  second.bias[0] = 1.0;
  auto r2 = (*rig.dev)->write_calibration(second, 2);
  ASSERT_TRUE(r2) << r2.error().message;
  EXPECT_EQ(r2->generation, 2U);
  auto now = (*rig.dev)->read_calibration();
  ASSERT_TRUE(now);
  EXPECT_DOUBLE_EQ(now->value.bias[0], 1.0);
  EXPECT_EQ(now->value, second);
  EXPECT_EQ(now->location.rfind("flash slot ", 0), 0U) << now->location;
}

TEST(WireDevice, WriteCalibrationNakNamesStepAndKeepsOldRecord) {
  FakeWirePeer::Options opt;
  opt.nak_writes = true;
  Rig rig(opt);
  ASSERT_TRUE(rig.dev);
  auto r = (*rig.dev)->write_calibration(sample_calibration(), 1);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kNak);
  EXPECT_NE(r.error().message.find("stage"), std::string::npos) << r.error().message;
  EXPECT_EQ(rig.peer->active_generation(), 0U);
}

TEST(WireDevice, WriteCalibrationReadBackMismatchStopsBeforeCommit) {
  FakeWirePeer::Options opt;
  opt.corrupt_staged = true;
  Rig rig(opt);
  ASSERT_TRUE(rig.dev);
  auto r = (*rig.dev)->write_calibration(sample_calibration(), 1);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kVerifyFailed);
  EXPECT_NE(r.error().message.find("bias[1]"), std::string::npos) << r.error().message;
  EXPECT_EQ(rig.peer->active_generation(), 0U);
}

TEST(WireDevice, InvalidRecordRejectedBeforeTouchingDevice) {
  Rig rig({});
  ASSERT_TRUE(rig.dev);
  Calibration bad = sample_calibration();
  bad.model = "m99";
  auto r = (*rig.dev)->write_calibration(bad, 1);
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(r.error().message.rfind("record: ", 0), 0U) << r.error().message;
  Calibration huge = sample_calibration();
  huge.bias[2] = 1e39;
  auto r2 = (*rig.dev)->write_calibration(huge, 1);
  ASSERT_FALSE(r2);
  EXPECT_NE(r2.error().message.find("bias[2]"), std::string::npos) << r2.error().message;
  EXPECT_EQ(rig.peer->active_generation(), 0U);
}

TEST(WireDevice, SilentPeerTimesOutProbe) {
  FakeWirePeer::Options opt;
  opt.silent = true;
  WireOptions wopt;
  wopt.probe_timeout_ms = 30;
  wopt.probe_attempts = 2;
  Rig rig(opt, wopt);
  ASSERT_FALSE(rig.dev);
  EXPECT_EQ(rig.dev.error().code, ErrorCode::kTimeout);
}

TEST(WireDevice, PeerVanishingIsReportedGone) {
  Rig rig({});
  ASSERT_TRUE(rig.dev);
  SampleRing ring(4096);
  ASSERT_TRUE((*rig.dev)->start_stream(ring));
  rig.peer->stop();  // closes its end
  for (int i = 0; i < 200 && !(*rig.dev)->gone(); ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_TRUE((*rig.dev)->gone());
  auto r = (*rig.dev)->read_calibration();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone);
  EXPECT_TRUE((*rig.dev)->stop_stream());
}

TEST(WireDevice, RetransmitsWithTheSameSeq) {
  FakeWirePeer::Options opt;
  opt.ignore_first_get_info = true;
  WireOptions wopt;
  wopt.probe_timeout_ms = 50;
  Rig rig(opt, wopt);
  ASSERT_TRUE(rig.dev) << rig.dev.error().message;
  const auto seqs = rig.peer->get_info_seqs();
  ASSERT_EQ(seqs.size(), 2U);
  EXPECT_EQ(seqs[0], seqs[1]);
}

TEST(WireDevice, LostCommitReplyIsResolvedByCalRead) {
  FakeWirePeer::Options opt;
  opt.lose_first_commit_reply = true;
  WireOptions wopt;
  wopt.flash_timeout_ms = 50;
  Rig rig(opt, wopt);
  ASSERT_TRUE(rig.dev);
  auto r = (*rig.dev)->write_calibration(sample_calibration(), 1);
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->generation, 1U);
  EXPECT_EQ(rig.peer->commits(), 1);  // the retry was refused (no_staged), not written twice
}

TEST(Mailbox, LateReplyAfterTimeoutIsDropped) {
  wire::Mailbox box;
  box.expect(7);
  auto r = box.wait(7, std::chrono::milliseconds(5));
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kTimeout);
  EXPECT_FALSE(box.deliver(7, {proto::MsgType::kAck, {}}));
  EXPECT_EQ(box.unexpected_replies(), 1U);
}

TEST(Mailbox, FailAllWakesWaiter) {
  wire::Mailbox box;
  box.expect(1);
  std::thread t([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    box.fail_all({ErrorCode::kDeviceGone, "unplugged"});
  });
  auto r = box.wait(1, std::chrono::seconds(10));
  t.join();
  ASSERT_FALSE(r);
  EXPECT_EQ(r.error().code, ErrorCode::kDeviceGone);
}

// Scripted device for the write sequence alone.
struct ScriptedCal final : wire::CalRequests {
  proto::CalInfo active{};
  cal_record staged{};
  bool nak_commit = false;
  bool corrupt_confirm = false;
  int stages = 0;
  Result<proto::CalInfo> cal_read() override { return active; }
  Result<void> cal_stage(const cal_record& r) override {
    ++stages;
    staged = r;
    return {};
  }
  Result<proto::CalInfo> cal_read_staged() override { return proto::CalInfo{0, staged.generation, true, staged}; }
  Result<proto::CalInfo> cal_commit(std::uint32_t g, int& attempts) override {
    attempts = 1;
    if (nak_commit) return fail(ErrorCode::kNak, "CAL_COMMIT refused: flash_error");
    active = proto::CalInfo{1, g, true, staged};
    return active;
  }
  Result<proto::CalInfo> cal_confirm(std::uint32_t) override {
    proto::CalInfo c = active;
    if (corrupt_confirm) c.record.matrix[8] = 0.0F;
    return c;
  }
};

TEST(CalWrite, StepsNamedInErrors) {
  ScriptedCal ok;
  ok.active = proto::CalInfo{0, 7, true, sample_record()};
  auto r = wire::write_calibration_sequence(ok, sample_record());
  ASSERT_TRUE(r) << r.error().message;
  EXPECT_EQ(r->generation, 8U);  // generation 0 → active + 1

  ScriptedCal old_gen;
  old_gen.active = proto::CalInfo{0, 7, true, sample_record()};
  cal_record stale = sample_record();
  stale.generation = 7;
  auto r2 = wire::write_calibration_sequence(old_gen, stale);
  ASSERT_FALSE(r2);
  EXPECT_EQ(r2.error().code, ErrorCode::kInvalidArgument);
  EXPECT_EQ(old_gen.stages, 0);

  ScriptedCal nak;
  nak.nak_commit = true;
  auto r3 = wire::write_calibration_sequence(nak, sample_record());
  ASSERT_FALSE(r3);
  EXPECT_EQ(r3.error().code, ErrorCode::kNak);
  EXPECT_EQ(r3.error().message.rfind("commit: ", 0), 0U) << r3.error().message;

  ScriptedCal reload;
  reload.corrupt_confirm = true;
  auto r4 = wire::write_calibration_sequence(reload, sample_record());
  ASSERT_FALSE(r4);
  EXPECT_EQ(r4.error().code, ErrorCode::kVerifyFailed);
  EXPECT_NE(r4.error().message.find("reloaded from flash differs in matrix[8]"), std::string::npos);
}

TEST(RecordMapping, RoundTripsAndSaysWhatItCannotStore) {
  const Calibration c = sample_calibration();
  EXPECT_EQ(c.model, "m9");
  auto rec = wire::record_from_calibration(c, 5);
  ASSERT_TRUE(rec);
  EXPECT_EQ(rec->generation, 5U);
  EXPECT_EQ(rec->model_id, CAL_MODEL_M9);
  EXPECT_EQ(rec->flags, 0);
  EXPECT_EQ(wire::calibration_from_record(*rec), c);

  Calibration qt = c;
  qt.model = "m12q+t";
  qt.quadratic = {1e-7, 0.0, 0.0};
  qt.bias_tc = {0.5, 0.0, 0.0};
  qt.ref_temp_c = 25.0;
  auto rq = wire::record_from_calibration(qt, 1);
  ASSERT_TRUE(rq);
  EXPECT_EQ(rq->model_id, CAL_MODEL_M12Q);
  EXPECT_EQ(rq->flags, CAL_FLAG_QUADRATIC | CAL_FLAG_TEMPERATURE);
  EXPECT_EQ(wire::calibration_from_record(*rq).model, "m12q+t");
  EXPECT_TRUE(wire::plan_record_storage(qt).complete);

  Calibration dropped = qt;
  dropped.model = "m9";  // carries neither quadratic nor temperature terms
  const StoragePlan plan = wire::plan_record_storage(dropped);
  EXPECT_FALSE(plan.complete);
  EXPECT_EQ(plan.host_side, "quadratic terms, temperature terms");
  EXPECT_EQ(plan.on_device.quadratic, (std::array<double, 3>{}));
  EXPECT_EQ(plan.on_device.matrix[0], static_cast<double>(static_cast<float>(c.matrix[0])));

  Calibration unknown = c;
  unknown.model = "poly7";
  EXPECT_FALSE(wire::record_from_calibration(unknown, 1));
  EXPECT_FALSE(wire::plan_record_storage(unknown).complete);
}

TEST(CalCompare, NamesFirstDifferingField) {
  cal_record a = sample_record();
  cal_record b = a;
  EXPECT_FALSE(wire::first_difference(a, b));
  b.matrix[5] = 1.0F;
  EXPECT_EQ(wire::first_difference(a, b).value_or(""), "matrix[5]");
  b = a;
  b.calibrated_unix_s += 1;
  EXPECT_EQ(wire::first_difference(a, b).value_or(""), "calibrated_unix_s");
}

}  // namespace
}  // namespace calib::drivers
