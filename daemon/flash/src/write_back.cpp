// Flash write-back steps and the verification verdict (see write_back.hpp).
#include "calib/flash/write_back.hpp"

#include <array>
#include <cmath>
#include <string_view>

#include "calib/flash/record_convert.hpp"
#include "calibd_wire/record_mapping.hpp"

namespace calib::flash {
namespace {

// The driver names the failing step at the start of its message ("commit: NAK ...").
std::string step_of(const Error& e) {
  static constexpr std::array<std::string_view, 4> kSteps = {"stage", "readback", "commit", "confirm"};
  for (auto s : kSteps) {
    if (e.message.starts_with(s)) return std::string(s);
  }
  if (e.message.starts_with("read back") || e.message.starts_with("read-back")) return "readback";
  return "write";
}

std::expected<WriteReport, WriteFailure> failure(std::string step, Error e,
                                                 std::optional<std::uint32_t> kept) {
  return std::unexpected(WriteFailure{std::move(step), std::move(e), kept});
}

}  // namespace

std::expected<WriteReport, WriteFailure> write_record(drivers::Device& device, cal_record record) {
  if (!device.capabilities().flash_calibration) {
    return failure("check", Error{ErrorCode::kUnsupported, "device has no flash calibration"}, std::nullopt);
  }
  auto old = device.read_calibration();
  if (!old) return failure("read", old.error(), std::nullopt);
  WriteReport report;
  if (old->has_calibration) {
    report.previous_generation = old->generation;
    auto previous = drivers::wire::record_from_calibration(old->value, old->generation);
    if (previous) report.previous_record = *previous;
  }
  record.generation = old->has_calibration ? old->generation + 1 : 1;
  auto info = device.write_calibration(drivers::wire::calibration_from_record(record), record.generation);
  if (!info) return failure(step_of(info.error()), info.error(), report.previous_generation);
  if (!info->has_calibration || info->generation != record.generation) {
    return failure("check",
                   Error{ErrorCode::kVerifyFailed, "device reports generation " + std::to_string(info->generation) +
                                                       " after writing " + std::to_string(record.generation)},
                   info->has_calibration ? std::optional<std::uint32_t>(info->generation) : std::nullopt);
  }
  report.generation = info->generation;
  auto written = drivers::wire::record_from_calibration(info->value, info->generation);
  report.record = written ? *written : record;
  return report;
}

std::expected<WriteReport, WriteFailure> write_back(drivers::Device& device,
                                                    const solver::CalibrationResult& result,
                                                    std::uint64_t unix_s) {
  auto rec = record_from_result(result, 0, unix_s);
  if (!rec) return failure("record", rec.error(), std::nullopt);
  return write_record(device, *rec);
}

Result<std::uint32_t> restore_previous(drivers::Device& device, const cal_record& previous,
                                       std::uint32_t after_generation) {
  auto info = device.write_calibration(drivers::wire::calibration_from_record(previous), after_generation + 1);
  if (!info) return std::unexpected(info.error());
  return info->generation;
}

VerifyCheck check_verification(const Eigen::Vector3d& mean_mps2, const Eigen::Matrix3d& cov_mps2, int n,
                               const solver::CalibrationResult& r, double k) {
  VerifyCheck v;
  v.n = n;
  v.norm_mps2 = mean_mps2.norm();
  v.error_mps2 = v.norm_mps2 - r.g_mps2;
  const Eigen::Vector3d dir = v.norm_mps2 > 0 ? Eigen::Vector3d(mean_mps2 / v.norm_mps2) : Eigen::Vector3d::UnitZ();
  const double var_n = std::max(0.0, dir.dot(cov_mps2 * dir));
  // Norm error implied by the parameters' 1σ: relative scale error times g plus the bias
  // error mapped through K (largest axis, conservative).
  double rel_scale = 0.0;
  double bias_mps2 = 0.0;
  for (int i = 0; i < 3; ++i) {
    const double kii = std::abs(r.matrix(i, i));
    if (kii > 0) rel_scale = std::max(rel_scale, r.matrix_std(i, i) / kii);
    bias_mps2 = std::max(bias_mps2, kii * r.bias_std[i]);
  }
  const double sigma_param = std::hypot(rel_scale * r.g_mps2, bias_mps2);
  const double rms_fit = r.rms_norm_error_after;
  v.tolerance_mps2 = k * std::sqrt(var_n / std::max(1, n) + rms_fit * rms_fit + sigma_param * sigma_param) +
                     1e-5 * r.g_mps2;
  v.passed = n > 0 && std::isfinite(v.error_mps2) && std::abs(v.error_mps2) <= v.tolerance_mps2;
  return v;
}

}  // namespace calib::flash
