// SPDX-License-Identifier: MIT
// Implements the calibration write sequence (see cal_write.hpp for the steps and failures).
#include "calibd_wire/cal_write.hpp"

#include <array>
#include <optional>
#include <string>

#include "calibd_wire/cal_compare.hpp"

namespace calib::drivers::wire {
namespace {

Error at_step(const Error& e, const char* step) {
  return Error{e.code, std::string(step) + ": " + e.message};
}

std::optional<std::string> verify(const proto::CalInfo& info, const cal_record& want) {
  if (!info.has_record) return std::string("has_record");
  return first_difference(want, info.record);
}

}  // namespace

Result<proto::CalInfo> write_calibration_sequence(CalRequests& device, const cal_record& record) {
  std::array<std::uint8_t, CAL_RECORD_SIZE> bytes{};
  cal_record_serialize(&record, bytes.data());
  cal_record checked{};
  if (const int st = cal_record_parse(bytes.data(), &checked); st != CAL_RECORD_OK) {
    return fail(ErrorCode::kInvalidArgument, "record: invalid (status " + std::to_string(st) + ")");
  }
  auto active = device.cal_read();
  if (!active) return std::unexpected(at_step(active.error(), "read"));
  cal_record want = record;
  if (want.generation == 0) want.generation = active->generation + 1;
  if (active->has_record && want.generation <= active->generation) {
    return fail(ErrorCode::kInvalidArgument, "record: generation " + std::to_string(want.generation) +
                                                 " not above active " + std::to_string(active->generation));
  }
  if (auto r = device.cal_stage(want); !r) return std::unexpected(at_step(r.error(), "stage"));
  auto staged = device.cal_read_staged();
  if (!staged) return std::unexpected(at_step(staged.error(), "readback"));
  if (auto d = verify(*staged, want)) {
    return fail(ErrorCode::kVerifyFailed, "readback: staged record differs in " + *d);
  }
  // A retried commit whose first attempt succeeded (reply lost) is NAKed no_staged or
  // generation_mismatch; CAL_READ then tells whether the commit happened (README §6).
  int attempts = 0;
  auto committed = device.cal_commit(want.generation, attempts);
  if (!committed && committed.error().code == ErrorCode::kNak && attempts > 1) {
    auto now = device.cal_read();
    if (now && now->has_record && now->generation == want.generation) committed = now;
  }
  if (!committed) return std::unexpected(at_step(committed.error(), "commit"));
  if (auto d = verify(*committed, want)) {
    return fail(ErrorCode::kVerifyFailed, "commit: committed record differs in " + *d);
  }
  auto confirmed = device.cal_confirm(want.generation);
  if (!confirmed) return std::unexpected(at_step(confirmed.error(), "confirm"));
  if (auto d = verify(*confirmed, want)) {
    return fail(ErrorCode::kVerifyFailed, "confirm: record reloaded from flash differs in " + *d);
  }
  return confirmed;
}

}  // namespace calib::drivers::wire
