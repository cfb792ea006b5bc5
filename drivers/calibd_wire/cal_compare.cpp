// SPDX-License-Identifier: MIT
// Implements the field-by-field record comparison (see cal_compare.hpp).
#include "calibd_wire/cal_compare.hpp"

#include <bit>
#include <cstdint>

namespace calib::drivers::wire {
namespace {

bool same_bits(float a, float b) {
  return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b);
}

template <std::size_t N>
std::optional<std::string> diff_array(const char* name, const float (&a)[N], const float (&b)[N]) {
  for (std::size_t i = 0; i < N; ++i) {
    if (!same_bits(a[i], b[i])) return std::string(name) + "[" + std::to_string(i) + "]";
  }
  return std::nullopt;
}

}  // namespace

std::optional<std::string> first_difference(const cal_record& want, const cal_record& got) {
  if (want.generation != got.generation) return "generation";
  if (want.model_id != got.model_id) return "model_id";
  if (want.flags != got.flags) return "flags";
  if (auto d = diff_array("matrix", want.matrix, got.matrix)) return d;
  if (auto d = diff_array("bias", want.bias, got.bias)) return d;
  if (auto d = diff_array("quadratic", want.quadratic, got.quadratic)) return d;
  if (auto d = diff_array("bias_tc", want.bias_tc, got.bias_tc)) return d;
  if (auto d = diff_array("scale_tc", want.scale_tc, got.scale_tc)) return d;
  if (!same_bits(want.ref_temp_c, got.ref_temp_c)) return "ref_temp_c";
  if (!same_bits(want.g_mps2, got.g_mps2)) return "g_mps2";
  if (want.calibrated_unix_s != got.calibrated_unix_s) return "calibrated_unix_s";
  return std::nullopt;
}

}  // namespace calib::drivers::wire
