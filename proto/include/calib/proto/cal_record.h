/* SPDX-License-Identifier: MIT */
/* Calibration record: the bytes that live in a device's flash slot and travel in
 * CAL_STAGE / CAL_INFO messages. Plain C11, no heap, so real firmware can reuse it.
 *
 * Canonical model (proto/wire/calibration-record.md):
 *   ũ = u − (bias + bias_tc·(T − ref_temp_c))           counts
 *   a = K · diag(1 + scale_tc·(T − ref_temp_c)) · (ũ + quadratic∘ũ²)   m/s²
 * Terms not flagged in `flags` are zero and ignored.
 *
 * Serialized layout (little-endian, CAL_RECORD_SIZE bytes, CRC-32C over bytes 0..123):
 *   0 magic u32 | 4 format_version u16 | 6 model_id u16 | 8 generation u32 | 12 flags u16
 *   14 reserved u16 (0) | 16 matrix f32[9] row-major | 52 bias f32[3] | 64 quadratic f32[3]
 *   76 bias_tc f32[3] | 88 scale_tc f32[3] | 100 ref_temp_c f32 | 104 g_mps2 f32
 *   108 calibrated_unix_s u64 | 116 reserved u8[8] (0) | 124 crc32c u32
 */
#ifndef CALIB_PROTO_CAL_RECORD_H
#define CALIB_PROTO_CAL_RECORD_H

#include <stddef.h>
#include <stdint.h>

#ifdef __cplusplus
extern "C" {
#endif

#define CAL_RECORD_MAGIC 0x424C4143u /* bytes "CALB" */
#define CAL_RECORD_FORMAT_VERSION 1u
#define CAL_RECORD_SIZE 128u

/* Append-only model ids. */
enum cal_model_id {
  CAL_MODEL_NONE = 0,
  CAL_MODEL_M6 = 1,
  CAL_MODEL_M9 = 2,
  CAL_MODEL_M12 = 3,
  CAL_MODEL_M9Q = 4,
  CAL_MODEL_M12Q = 5
};

#define CAL_FLAG_QUADRATIC 0x0001u
#define CAL_FLAG_TEMPERATURE 0x0002u

typedef struct cal_record {   // NOLINT(readability-identifier-naming): C names of the firmware ABI
  uint32_t generation;        /* strictly increasing per device */
  uint16_t model_id;          /* enum cal_model_id */
  uint16_t flags;             /* CAL_FLAG_* */
  float matrix[9];            /* K, row-major, m/s² per count */
  float bias[3];              /* b, counts */
  float quadratic[3];         /* q, 1/count */
  float bias_tc[3];           /* counts per °C */
  float scale_tc[3];          /* 1/°C */
  float ref_temp_c;           /* T0, °C */
  float g_mps2;               /* gravity the fit assumed, m/s² */
  uint64_t calibrated_unix_s; /* when the fit was made */
} cal_record;

enum cal_record_status {
  CAL_RECORD_OK = 0,
  CAL_RECORD_BAD_MAGIC = -1,
  CAL_RECORD_BAD_VERSION = -2,
  CAL_RECORD_BAD_CRC = -3,
  CAL_RECORD_BAD_VALUE = -4 /* unknown model id, non-finite number, reserved bits set */
};

/* CRC-32C (Castagnoli, reflected 0x82F63B78, init/xorout 0xFFFFFFFF).
 * Chain calls by passing the previous result as `crc`; start with 0. */
uint32_t cal_crc32c(uint32_t crc, const void* data, size_t len);

/* Writes exactly CAL_RECORD_SIZE bytes (magic, version and CRC filled in). */
void cal_record_serialize(const cal_record* rec, uint8_t out[CAL_RECORD_SIZE]);

/* Validates magic, version, CRC and values; fills *out only on CAL_RECORD_OK. */
int cal_record_parse(const uint8_t in[CAL_RECORD_SIZE], cal_record* out);

/* Applies the record to raw counts (device-side calibrated output). temp_c is
 * ignored unless CAL_FLAG_TEMPERATURE is set. */
void cal_record_apply(const cal_record* rec, const int32_t raw[3], float temp_c, float out_mps2[3]);

#ifdef __cplusplus
}
#endif
#endif
