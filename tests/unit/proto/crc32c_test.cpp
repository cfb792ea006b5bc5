// SPDX-License-Identifier: MIT
// CRC-32C: the standard check value, chaining, a bitwise reference, and equality of the
// SSE4.2 and table implementations on random buffers of every small length and alignment.
#include <gtest/gtest.h>

#include <cstring>
#include <random>
#include <vector>

#include "cal_crc32c_impl.h"
#include "calib/proto/cal_record.h"

namespace {

std::uint32_t crc32c_bitwise(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xFFFFFFFFU;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) {
      c = (c & 1U) != 0 ? (c >> 1) ^ 0x82F63B78U : c >> 1;
    }
  }
  return ~c;
}

TEST(Crc32c, CheckValue) {
  const char* check = "123456789";
  EXPECT_EQ(cal_crc32c(0, check, 9), 0xE3069283U);
  EXPECT_EQ(cal_crc32c_table(0, check, 9), 0xE3069283U);
  if (cal_crc32c_hw_available() != 0) {
    EXPECT_EQ(cal_crc32c_hw(0, check, 9), 0xE3069283U);
  }
  EXPECT_EQ(cal_crc32c(0, check, 0), 0U);
}

TEST(Crc32c, KnownVectorsFromRfc3720) {
  // iSCSI (RFC 3720 B.4): 32 bytes of zeros, of 0xFF, and an incrementing pattern.
  std::uint8_t buf[32];
  std::memset(buf, 0, sizeof buf);
  EXPECT_EQ(cal_crc32c(0, buf, sizeof buf), 0x8A9136AAU);
  std::memset(buf, 0xFF, sizeof buf);
  EXPECT_EQ(cal_crc32c(0, buf, sizeof buf), 0x62A8AB43U);
  for (int i = 0; i < 32; ++i) buf[i] = static_cast<std::uint8_t>(i);
  EXPECT_EQ(cal_crc32c(0, buf, sizeof buf), 0x46DD794EU);
}

TEST(Crc32c, ChainingEqualsOneShot) {
  std::mt19937 rng(1);
  std::vector<std::uint8_t> buf(1000);
  for (auto& b : buf) b = static_cast<std::uint8_t>(rng());
  const std::uint32_t whole = cal_crc32c(0, buf.data(), buf.size());
  for (std::size_t split : {0U, 1U, 7U, 8U, 9U, 500U, 999U, 1000U}) {
    const std::uint32_t a = cal_crc32c(0, buf.data(), split);
    EXPECT_EQ(cal_crc32c(a, buf.data() + split, buf.size() - split), whole) << split;
  }
}

TEST(Crc32c, TableMatchesBitwiseReference) {
  std::mt19937 rng(2);
  std::vector<std::uint8_t> buf(600);
  for (int trial = 0; trial < 500; ++trial) {
    const std::size_t n = rng() % buf.size();
    for (std::size_t i = 0; i < n; ++i) buf[i] = static_cast<std::uint8_t>(rng());
    ASSERT_EQ(cal_crc32c_table(0, buf.data(), n), crc32c_bitwise(buf.data(), n)) << n;
  }
}

TEST(Crc32c, HardwareMatchesTableOnRandomBuffers) {
  if (cal_crc32c_hw_available() == 0) {
    GTEST_SKIP() << "CPU without SSE4.2: only the table path exists here";
  }
  std::mt19937_64 rng(3);
  std::vector<std::uint8_t> buf(4096 + 16);
  for (int trial = 0; trial < 20000; ++trial) {
    const std::size_t offset = rng() % 16;  // unaligned starts
    const std::size_t n = trial < 1024 ? static_cast<std::size_t>(trial) : rng() % 4096;
    for (std::size_t i = 0; i < n; ++i) buf[offset + i] = static_cast<std::uint8_t>(rng());
    const auto seed = static_cast<std::uint32_t>(rng());
    ASSERT_EQ(cal_crc32c_hw(seed, buf.data() + offset, n), cal_crc32c_table(seed, buf.data() + offset, n))
        << "n=" << n << " offset=" << offset;
  }
}

}  // namespace
