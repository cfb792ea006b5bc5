// SPDX-License-Identifier: MIT
// Calibration record: byte layout, round trip, rejection of bad magic, version, CRC,
// non-finite values, unknown model/flags and reserved bytes, every single-bit flip, and the
// canonical model applied by cal_record_apply.
#include "calib/proto/cal_record.h"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#include "golden_cases.hpp"

namespace {

using Bytes = std::array<std::uint8_t, CAL_RECORD_SIZE>;

Bytes serialize(const cal_record& r) {
  Bytes b{};
  cal_record_serialize(&r, b.data());
  return b;
}

void reseal(Bytes& b) {  // recompute the CRC after a deliberate edit
  const std::uint32_t crc = cal_crc32c(0, b.data(), 124);
  for (int i = 0; i < 4; ++i) b[124 + i] = static_cast<std::uint8_t>(crc >> (8 * i));
}

void put_f32(Bytes& b, std::size_t off, float f) {
  std::uint32_t bits;
  std::memcpy(&bits, &f, 4);
  for (int i = 0; i < 4; ++i) b[off + i] = static_cast<std::uint8_t>(bits >> (8 * i));
}

TEST(CalRecord, LayoutIsLittleEndianAtDocumentedOffsets) {
  const cal_record r = calib::proto::golden::record();
  const Bytes b = serialize(r);
  EXPECT_EQ(std::memcmp(b.data(), "CALB", 4), 0);
  EXPECT_EQ(b[4], 1);
  EXPECT_EQ(b[5], 0);
  EXPECT_EQ(b[6], CAL_MODEL_M9);
  EXPECT_EQ(b[8], 3);  // generation
  float k0 = 0;
  std::uint32_t bits = b[16] | (b[17] << 8) | (b[18] << 16) | (static_cast<std::uint32_t>(b[19]) << 24);
  std::memcpy(&k0, &bits, 4);
  EXPECT_EQ(k0, r.matrix[0]);
  for (std::size_t i = 116; i < 124; ++i) EXPECT_EQ(b[i], 0) << i;
  const std::uint32_t crc = b[124] | (b[125] << 8) | (b[126] << 16) | (static_cast<std::uint32_t>(b[127]) << 24);
  EXPECT_EQ(crc, cal_crc32c(0, b.data(), 124));
}

TEST(CalRecord, RoundTrip) {
  cal_record r = calib::proto::golden::record();
  r.flags = CAL_FLAG_QUADRATIC | CAL_FLAG_TEMPERATURE;
  r.model_id = CAL_MODEL_M12Q;
  r.quadratic[1] = -1.5e-7F;
  r.bias_tc[2] = 0.25F;
  r.scale_tc[0] = -2e-4F;
  r.calibrated_unix_s = 0xFEDCBA9876543210ULL;
  const Bytes b = serialize(r);
  cal_record out{};
  ASSERT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_OK);
  EXPECT_EQ(serialize(out), b);
  EXPECT_EQ(out.calibrated_unix_s, r.calibrated_unix_s);
  EXPECT_EQ(out.quadratic[1], r.quadratic[1]);
}

TEST(CalRecord, RejectsBadMagicVersionCrc) {
  const Bytes good = serialize(calib::proto::golden::record());
  cal_record out{};
  Bytes b = good;
  b[0] ^= 0x01;
  reseal(b);
  EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_MAGIC);
  b = good;
  b[4] = 2;
  reseal(b);
  EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_VERSION);
  b = good;
  b[40] ^= 0x10;
  EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_CRC);
  Bytes erased;
  erased.fill(0xFF);  // blank NOR flash
  EXPECT_EQ(cal_record_parse(erased.data(), &out), CAL_RECORD_BAD_MAGIC);
  Bytes zeros{};
  EXPECT_EQ(cal_record_parse(zeros.data(), &out), CAL_RECORD_BAD_MAGIC);
}

TEST(CalRecord, RejectsNonFiniteAndUnknownValues) {
  const Bytes good = serialize(calib::proto::golden::record());
  cal_record out{};
  const float bad_values[] = {std::numeric_limits<float>::quiet_NaN(), std::numeric_limits<float>::infinity(),
                              -std::numeric_limits<float>::infinity()};
  for (float v : bad_values) {
    for (std::size_t off = 16; off <= 104; off += 4) {  // every float field
      Bytes b = good;
      put_f32(b, off, v);
      reseal(b);
      EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_VALUE) << "offset " << off;
    }
  }
  Bytes b = good;
  b[6] = 0;  // CAL_MODEL_NONE
  reseal(b);
  EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_VALUE);
  b = good;
  b[6] = 6;  // unknown model
  reseal(b);
  EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_VALUE);
  b = good;
  b[12] = 0x04;  // unknown flag
  reseal(b);
  EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_VALUE);
  for (std::size_t off : {14U, 15U, 116U, 123U}) {  // reserved bytes
    b = good;
    b[off] = 1;
    reseal(b);
    EXPECT_EQ(cal_record_parse(b.data(), &out), CAL_RECORD_BAD_VALUE) << off;
  }
}

TEST(CalRecord, EverySingleBitFlipIsRejected) {
  const Bytes good = serialize(calib::proto::golden::record());
  cal_record out{};
  for (std::size_t bit = 0; bit < CAL_RECORD_SIZE * 8; ++bit) {
    Bytes b = good;
    b[bit / 8] ^= static_cast<std::uint8_t>(1U << (bit % 8));
    EXPECT_NE(cal_record_parse(b.data(), &out), CAL_RECORD_OK) << "bit " << bit;
  }
}

TEST(CalRecord, ParseLeavesOutputUntouchedOnFailure) {
  Bytes b = serialize(calib::proto::golden::record());
  b[50] ^= 1;
  cal_record out{};
  out.generation = 77;
  EXPECT_NE(cal_record_parse(b.data(), &out), CAL_RECORD_OK);
  EXPECT_EQ(out.generation, 77U);
}

TEST(CalRecord, ApplyImplementsCanonicalModel) {
  cal_record r{};
  r.model_id = CAL_MODEL_M12Q;
  const float k[9] = {0.01F, 0.001F, 0.0F, -0.002F, 0.02F, 0.0F, 0.0F, 0.003F, 0.005F};
  std::memcpy(r.matrix, k, sizeof k);
  r.bias[0] = 10;
  r.bias[1] = -20;
  r.bias[2] = 5;
  const std::int32_t raw[3] = {110, 80, 2005};
  float a[3];
  cal_record_apply(&r, raw, 40.0F, a);  // no flags: quadratic and temperature ignored
  // ũ = (100, 100, 2000): a = K·ũ
  EXPECT_NEAR(a[0], 0.01 * 100 + 0.001 * 100, 1e-5);
  EXPECT_NEAR(a[1], -0.002 * 100 + 0.02 * 100, 1e-5);
  EXPECT_NEAR(a[2], 0.003 * 100 + 0.005 * 2000, 1e-4);

  r.flags = CAL_FLAG_QUADRATIC | CAL_FLAG_TEMPERATURE;
  r.quadratic[2] = 1e-5F;
  r.bias_tc[0] = 0.5F;  // counts/°C
  r.scale_tc[1] = 1e-3F;
  r.ref_temp_c = 20.0F;
  cal_record_apply(&r, raw, 40.0F, a);
  // dT = 20: b_x = 10 + 10 = 20 → ũ_x = 90; ũ_y = 100 scaled by 1.02; ũ_z = 2000 + 1e-5·2000² =
  // 2040
  const double ux = 90, uy = 100 * 1.02, uz = 2040;
  EXPECT_NEAR(a[0], 0.01 * ux + 0.001 * uy, 1e-4);
  EXPECT_NEAR(a[1], -0.002 * ux + 0.02 * uy, 1e-4);
  EXPECT_NEAR(a[2], 0.003 * uy + 0.005 * uz, 1e-3);
}

}  // namespace
