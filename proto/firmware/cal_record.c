/* SPDX-License-Identifier: MIT */
/* Calibration record codec: the 128 bytes that live in a flash slot and travel in
 * CAL_STAGE / CAL_INFO payloads (layout: calib/proto/cal_record.h and
 * proto/wire/calibration-record.md).
 *
 * Problem: a record read back from NOR flash or off the wire may be blank (0xFF), torn by a
 * power cut, bit-flipped, written by a newer firmware, or simply garbage. Parsing must tell
 * all of these apart from a good record without trusting any field before the CRC and
 * without undefined behaviour on any input: magic, then format version, then CRC-32C over
 * bytes 0..123, then every value (known model id, known flag bits, zero reserved bytes,
 * finite floats). Serialization is explicit little-endian byte by byte, so the bytes are the
 * same on any CPU and compiler (no struct memcpy, no padding, no endianness assumptions).
 *
 * Canonical model applied on the device (cal_record_apply):
 *   ũ = u − (b + b_tc·(T − T0))                         counts
 *   a = K · diag(1 + s_tc·(T − T0)) · (ũ + q∘ũ²)        m/s²
 * Terms whose flag is clear are ignored (treated as zero).
 */
#include "calib/proto/cal_record.h"

#include <string.h>

enum {
  kOffMagic = 0,
  kOffVersion = 4,
  kOffModel = 6,
  kOffGeneration = 8,
  kOffFlags = 12,
  kOffReserved0 = 14,
  kOffMatrix = 16,
  kOffBias = 52,
  kOffQuadratic = 64,
  kOffBiasTc = 76,
  kOffScaleTc = 88,
  kOffRefTemp = 100,
  kOffG = 104,
  kOffUnixS = 108,
  kOffReserved1 = 116,
  kReserved1Size = 8,
  kOffCrc = 124
};

#define CAL_FLAGS_KNOWN (CAL_FLAG_QUADRATIC | CAL_FLAG_TEMPERATURE)

static void put_u16(uint8_t* p, uint16_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
}

static void put_u32(uint8_t* p, uint32_t v) {
  p[0] = (uint8_t)v;
  p[1] = (uint8_t)(v >> 8);
  p[2] = (uint8_t)(v >> 16);
  p[3] = (uint8_t)(v >> 24);
}

static void put_u64(uint8_t* p, uint64_t v) {
  put_u32(p, (uint32_t)v);
  put_u32(p + 4, (uint32_t)(v >> 32));
}

static void put_f32(uint8_t* p, float f) {
  uint32_t bits;
  memcpy(&bits, &f, sizeof bits);
  put_u32(p, bits);
}

static void put_f32s(uint8_t* p, const float* f, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    put_f32(p + 4 * i, f[i]);
  }
}

static uint16_t get_u16(const uint8_t* p) {
  return (uint16_t)(p[0] | (p[1] << 8));
}

static uint32_t get_u32(const uint8_t* p) {
  return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) | ((uint32_t)p[3] << 24);
}

static uint64_t get_u64(const uint8_t* p) {
  return (uint64_t)get_u32(p) | ((uint64_t)get_u32(p + 4) << 32);
}

/* Returns 0 when the float is NaN or infinite (exponent bits all ones), 1 otherwise. */
static int get_f32_finite(const uint8_t* p, float* out) {
  uint32_t bits = get_u32(p);
  if ((bits & 0x7F800000u) == 0x7F800000u) {
    return 0;
  }
  memcpy(out, &bits, sizeof bits);
  return 1;
}

static int get_f32s_finite(const uint8_t* p, float* out, size_t n) {
  for (size_t i = 0; i < n; ++i) {
    if (!get_f32_finite(p + 4 * i, &out[i])) {
      return 0;
    }
  }
  return 1;
}

void cal_record_serialize(const cal_record* rec, uint8_t out[CAL_RECORD_SIZE]) {
  memset(out, 0, CAL_RECORD_SIZE);
  put_u32(out + kOffMagic, CAL_RECORD_MAGIC);
  put_u16(out + kOffVersion, (uint16_t)CAL_RECORD_FORMAT_VERSION);
  put_u16(out + kOffModel, rec->model_id);
  put_u32(out + kOffGeneration, rec->generation);
  put_u16(out + kOffFlags, rec->flags);
  put_f32s(out + kOffMatrix, rec->matrix, 9);
  put_f32s(out + kOffBias, rec->bias, 3);
  put_f32s(out + kOffQuadratic, rec->quadratic, 3);
  put_f32s(out + kOffBiasTc, rec->bias_tc, 3);
  put_f32s(out + kOffScaleTc, rec->scale_tc, 3);
  put_f32(out + kOffRefTemp, rec->ref_temp_c);
  put_f32(out + kOffG, rec->g_mps2);
  put_u64(out + kOffUnixS, rec->calibrated_unix_s);
  put_u32(out + kOffCrc, cal_crc32c(0, out, kOffCrc));
}

int cal_record_parse(const uint8_t in[CAL_RECORD_SIZE], cal_record* out) {
  if (get_u32(in + kOffMagic) != CAL_RECORD_MAGIC) {
    return CAL_RECORD_BAD_MAGIC;
  }
  if (get_u16(in + kOffVersion) != CAL_RECORD_FORMAT_VERSION) {
    return CAL_RECORD_BAD_VERSION;
  }
  if (get_u32(in + kOffCrc) != cal_crc32c(0, in, kOffCrc)) {
    return CAL_RECORD_BAD_CRC;
  }
  cal_record r;
  memset(&r, 0, sizeof r);
  r.model_id = get_u16(in + kOffModel);
  r.generation = get_u32(in + kOffGeneration);
  r.flags = get_u16(in + kOffFlags);
  if (r.model_id < CAL_MODEL_M6 || r.model_id > CAL_MODEL_M12Q) {
    return CAL_RECORD_BAD_VALUE;
  }
  if ((r.flags & ~CAL_FLAGS_KNOWN) != 0 || get_u16(in + kOffReserved0) != 0) {
    return CAL_RECORD_BAD_VALUE;
  }
  for (size_t i = 0; i < kReserved1Size; ++i) {
    if (in[kOffReserved1 + i] != 0) {
      return CAL_RECORD_BAD_VALUE;
    }
  }
  if (!get_f32s_finite(in + kOffMatrix, r.matrix, 9) || !get_f32s_finite(in + kOffBias, r.bias, 3) ||
      !get_f32s_finite(in + kOffQuadratic, r.quadratic, 3) || !get_f32s_finite(in + kOffBiasTc, r.bias_tc, 3) ||
      !get_f32s_finite(in + kOffScaleTc, r.scale_tc, 3) || !get_f32_finite(in + kOffRefTemp, &r.ref_temp_c) ||
      !get_f32_finite(in + kOffG, &r.g_mps2)) {
    return CAL_RECORD_BAD_VALUE;
  }
  r.calibrated_unix_s = get_u64(in + kOffUnixS);
  *out = r;
  return CAL_RECORD_OK;
}

void cal_record_apply(const cal_record* rec, const int32_t raw[3], float temp_c, float out_mps2[3]) {
  const int temperature = (rec->flags & CAL_FLAG_TEMPERATURE) != 0;
  const int quadratic = (rec->flags & CAL_FLAG_QUADRATIC) != 0;
  const float dt = temperature ? temp_c - rec->ref_temp_c : 0.0F;
  float v[3];
  for (int i = 0; i < 3; ++i) {
    const float bias = rec->bias[i] + (temperature ? rec->bias_tc[i] * dt : 0.0F);
    const float u = (float)raw[i] - bias;
    const float scale = temperature ? 1.0F + rec->scale_tc[i] * dt : 1.0F;
    v[i] = scale * (quadratic ? u + rec->quadratic[i] * u * u : u);
  }
  for (int r = 0; r < 3; ++r) {
    out_mps2[r] = rec->matrix[3 * r] * v[0] + rec->matrix[3 * r + 1] * v[1] + rec->matrix[3 * r + 2] * v[2];
  }
}
