/* SPDX-License-Identifier: MIT */
/* libFuzzer target: the C calibration record parser and CRC-32C (proto/firmware), which
 * build with clang -fsanitize=fuzzer here. Properties: no crash or UB on any 128 bytes; an
 * accepted record serializes back to the same bytes; the SSE4.2 and table CRCs agree.
 * Run: fuzz_cal_record -max_total_time=60 CORPUS_DIR */
#include <stdlib.h>
#include <string.h>

#include "cal_crc32c_impl.h"
#include "calib/proto/cal_record.h"

int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (cal_crc32c_hw_available() && cal_crc32c_hw(0, data, size) != cal_crc32c_table(0, data, size)) {
    abort();
  }
  if (size < CAL_RECORD_SIZE) {
    return 0;
  }
  /* Pass 1: the bytes as given. Pass 2: the same bytes with a correct CRC, so the fuzzer
   * also explores the value checks that sit behind the CRC. */
  uint8_t buf[CAL_RECORD_SIZE];
  memcpy(buf, data, CAL_RECORD_SIZE);
  for (int pass = 0; pass < 2; ++pass) {
    if (pass == 1) {
      const uint32_t crc = cal_crc32c(0, buf, CAL_RECORD_SIZE - 4);
      for (int i = 0; i < 4; ++i) {
        buf[CAL_RECORD_SIZE - 4 + i] = (uint8_t)(crc >> (8 * i));
      }
    }
    cal_record rec;
    if (cal_record_parse(buf, &rec) == CAL_RECORD_OK) {
      uint8_t again[CAL_RECORD_SIZE];
      cal_record_serialize(&rec, again);
      if (memcmp(again, buf, CAL_RECORD_SIZE) != 0) {
        abort();
      }
      float out[3];
      const int32_t raw[3] = {(int32_t)data[0], -(int32_t)data[1], 1 << 20};
      cal_record_apply(&rec, raw, 25.0F, out);
    }
  }
  return 0;
}
