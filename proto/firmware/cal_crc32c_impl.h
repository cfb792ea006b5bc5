/* SPDX-License-Identifier: MIT */
/* The two CRC-32C implementations behind cal_crc32c(), exposed so tests can prove they
 * agree. Production code calls cal_crc32c() (calib/proto/cal_record.h), which dispatches. */
#ifndef CALIB_PROTO_CAL_CRC32C_IMPL_H
#define CALIB_PROTO_CAL_CRC32C_IMPL_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

/* Portable table-driven CRC-32C; same contract as cal_crc32c(). */
uint32_t cal_crc32c_table(uint32_t crc, const void* data, size_t len);

/* Non-zero when the SSE4.2 crc32 instruction path is compiled in and the CPU has it. */
int cal_crc32c_hw_available(void);

/* SSE4.2 CRC-32C; same contract as cal_crc32c(). Only call when cal_crc32c_hw_available(). */
uint32_t cal_crc32c_hw(uint32_t crc, const void* data, size_t len);

#ifdef __cplusplus
}
#endif
#endif
