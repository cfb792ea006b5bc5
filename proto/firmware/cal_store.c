/* SPDX-License-Identifier: MIT */
/* Two-slot NOR flash calibration store (see cal_store.h and proto/wire/flash-storage.md).
 *
 * Survives: a power cut before, during (torn) or after every erase and program
 * operation of an update; a slot left half-erased, half-programmed or with a torn
 * marker; stale records of older generations; flash callbacks that report errors.
 * It never erases or programs the slot holding the highest valid generation, and it
 * programs the marker only after the record has been read back byte-exact. */
#include "cal_store.h"

#include <stddef.h>

static uint32_t align_up(uint32_t value, uint32_t unit) {
  return (value + unit - 1u) / unit * unit;
}

static int is_power_of_two(uint32_t v) {
  return v != 0u && (v & (v - 1u)) == 0u;
}

uint32_t cal_store_marker_offset(uint32_t program_unit) {
  return align_up(CAL_RECORD_SIZE, program_unit);
}

static void fill_bytes(uint8_t* p, uint8_t value, uint32_t len) {
  for (uint32_t i = 0; i < len; ++i) p[i] = value;
}

static void marker_bytes(uint8_t out[4]) {
  const uint32_t m = CAL_STORE_VALID_MARKER;
  out[0] = (uint8_t)(m & 0xFFu);
  out[1] = (uint8_t)((m >> 8) & 0xFFu);
  out[2] = (uint8_t)((m >> 16) & 0xFFu);
  out[3] = (uint8_t)((m >> 24) & 0xFFu);
}

int cal_store_init(cal_store* store, const cal_flash* flash, uint32_t slot0_addr, uint32_t slot1_addr) {
  if (store == NULL || flash == NULL || flash->read == NULL || flash->program == NULL || flash->erase_sector == NULL) {
    return CAL_STORE_ERR_CONFIG;
  }
  const uint32_t unit = flash->program_unit;
  const uint32_t sector = flash->sector_size;
  if (!is_power_of_two(unit) || unit > CAL_STORE_MAX_PROGRAM_UNIT || sector == 0u) {
    return CAL_STORE_ERR_CONFIG;
  }
  /* record units + one marker unit must fit in a sector */
  if (cal_store_marker_offset(unit) + align_up(4u, unit) > sector) return CAL_STORE_ERR_CONFIG;
  if (slot0_addr % sector != 0u || slot1_addr % sector != 0u) return CAL_STORE_ERR_CONFIG;
  if (slot0_addr / sector == slot1_addr / sector) return CAL_STORE_ERR_CONFIG;
  store->flash = *flash;
  store->slot_addr[0] = slot0_addr;
  store->slot_addr[1] = slot1_addr;
  return CAL_STORE_OK;
}

/* Reads one slot: 1 valid (record filled), 0 invalid, <0 I/O error. */
static int read_slot(const cal_store* store, uint32_t slot, cal_record* rec) {
  const cal_flash* f = &store->flash;
  const uint32_t base = store->slot_addr[slot];
  uint8_t marker[4];
  uint8_t expected[4];
  if (f->read(f->ctx, base + cal_store_marker_offset(f->program_unit), marker, 4u) != 0) {
    return CAL_STORE_ERR_IO;
  }
  marker_bytes(expected);
  for (uint32_t i = 0; i < 4u; ++i) {
    if (marker[i] != expected[i]) return 0;
  }
  uint8_t bytes[CAL_RECORD_SIZE];
  if (f->read(f->ctx, base, bytes, CAL_RECORD_SIZE) != 0) return CAL_STORE_ERR_IO;
  return cal_record_parse(bytes, rec) == CAL_RECORD_OK ? 1 : 0;
}

int cal_store_load(const cal_store* store, cal_store_state* state) {
  state->active_slot = CAL_STORE_NO_SLOT;
  state->generation = 0u;
  for (uint32_t s = 0; s < CAL_STORE_SLOTS; ++s) {
    cal_record rec;
    const int r = read_slot(store, s, &rec);
    if (r < 0) return r;
    state->slot_valid[s] = (uint8_t)r;
    state->slot_generation[s] = r == 1 ? rec.generation : 0u;
    /* Strictly greater: on an (impossible by construction) tie slot 0 wins. */
    if (r == 1 && (state->active_slot == CAL_STORE_NO_SLOT || rec.generation > state->generation)) {
      state->active_slot = (uint8_t)s;
      state->generation = rec.generation;
      state->record = rec;
    }
  }
  return state->active_slot == CAL_STORE_NO_SLOT ? CAL_STORE_EMPTY : CAL_STORE_OK;
}

/* Programs `len` bytes (a multiple of the unit) one program unit per operation. */
static int program_units(const cal_flash* f, uint32_t addr, const uint8_t* data, uint32_t len) {
  for (uint32_t off = 0; off < len; off += f->program_unit) {
    if (f->program(f->ctx, addr + off, data + off, f->program_unit) != 0) return CAL_STORE_ERR_IO;
  }
  return CAL_STORE_OK;
}

static int verify(const cal_flash* f, uint32_t addr, const uint8_t* expected, uint32_t len) {
  uint8_t chunk[64];
  for (uint32_t off = 0; off < len; off += (uint32_t)sizeof chunk) {
    const uint32_t n = len - off < (uint32_t)sizeof chunk ? len - off : (uint32_t)sizeof chunk;
    if (f->read(f->ctx, addr + off, chunk, n) != 0) return CAL_STORE_ERR_IO;
    for (uint32_t i = 0; i < n; ++i) {
      const uint8_t want = expected != NULL ? expected[off + i] : 0xFFu;
      if (chunk[i] != want) return CAL_STORE_ERR_VERIFY;
    }
  }
  return CAL_STORE_OK;
}

static int verify_zero(const cal_flash* f, uint32_t addr, uint32_t len) {
  uint8_t chunk[64];
  for (uint32_t off = 0; off < len; off += (uint32_t)sizeof chunk) {
    const uint32_t n = len - off < (uint32_t)sizeof chunk ? len - off : (uint32_t)sizeof chunk;
    if (f->read(f->ctx, addr + off, chunk, n) != 0) return CAL_STORE_ERR_IO;
    for (uint32_t i = 0; i < n; ++i) {
      if (chunk[i] != 0x00u) return CAL_STORE_ERR_VERIFY;
    }
  }
  return CAL_STORE_OK;
}

int cal_store_update(cal_store* store, const cal_record* rec) {
  if (store == NULL || rec == NULL) return CAL_STORE_ERR_CONFIG;
  const cal_flash* f = &store->flash;
  const uint32_t unit = f->program_unit;

  /* The record must be one load() would accept, or we would write a slot that
   * can never become valid (and report success). */
  uint8_t image[CAL_STORE_MAX_PROGRAM_UNIT > CAL_RECORD_SIZE ? CAL_STORE_MAX_PROGRAM_UNIT : CAL_RECORD_SIZE];
  const uint32_t record_len = cal_store_marker_offset(unit);
  fill_bytes(image, 0xFFu, (uint32_t)sizeof image);
  cal_record_serialize(rec, image);
  cal_record check;
  if (cal_record_parse(image, &check) != CAL_RECORD_OK) return CAL_STORE_ERR_RECORD;

  cal_store_state state;
  const int loaded = cal_store_load(store, &state);
  if (loaded < 0) return loaded;
  if (loaded == CAL_STORE_OK && rec->generation <= state.generation) {
    return CAL_STORE_ERR_GENERATION;
  }
  if (rec->generation == 0u) return CAL_STORE_ERR_GENERATION; /* 0 means "none" */

  /* Inactive slot: never the one holding the highest valid generation. */
  const uint32_t target = state.active_slot == 0u ? 1u : 0u;
  const uint32_t base = store->slot_addr[target];

  if (f->erase_sector(f->ctx, base) != 0) return CAL_STORE_ERR_IO;
  int r = verify(f, base, NULL, record_len + align_up(4u, unit));
  if (r != CAL_STORE_OK) return r;

  r = program_units(f, base, image, record_len);
  if (r != CAL_STORE_OK) return r;
  r = verify(f, base, image, record_len);
  if (r != CAL_STORE_OK) return r;

  uint8_t marker[CAL_STORE_MAX_PROGRAM_UNIT];
  const uint32_t marker_len = align_up(4u, unit);
  fill_bytes(marker, 0xFFu, marker_len);
  marker_bytes(marker);
  r = program_units(f, base + record_len, marker, marker_len);
  if (r != CAL_STORE_OK) return r;
  return verify(f, base + record_len, marker, marker_len);
}

int cal_store_revert(cal_store* store, uint32_t generation) {
  if (store == NULL) return CAL_STORE_ERR_CONFIG;
  const cal_flash* f = &store->flash;
  cal_store_state state;
  const int loaded = cal_store_load(store, &state);
  if (loaded < 0) return loaded;
  if (loaded != CAL_STORE_OK || state.generation != generation) return CAL_STORE_ERR_GENERATION;
  /* Clearing every bit of the marker unit: a torn program leaves a marker that is neither
   * exact nor erased (the slot is invalid, the revert happened) or the exact marker (the
   * operation did not happen); the other slot is not touched. */
  const uint32_t unit = f->program_unit;
  const uint32_t marker_addr = store->slot_addr[state.active_slot] + cal_store_marker_offset(unit);
  const uint32_t marker_len = align_up(4u, unit);
  uint8_t zeros[CAL_STORE_MAX_PROGRAM_UNIT];
  fill_bytes(zeros, 0x00u, marker_len);
  int r = program_units(f, marker_addr, zeros, marker_len);
  if (r != CAL_STORE_OK) return r;
  return verify_zero(f, marker_addr, marker_len);
}

const char* cal_store_status_name(int status) {
  switch (status) {
    case CAL_STORE_OK:
      return "ok";
    case CAL_STORE_EMPTY:
      return "empty";
    case CAL_STORE_ERR_CONFIG:
      return "config";
    case CAL_STORE_ERR_IO:
      return "io";
    case CAL_STORE_ERR_VERIFY:
      return "verify";
    case CAL_STORE_ERR_GENERATION:
      return "generation";
    case CAL_STORE_ERR_RECORD:
      return "record";
    default:
      return "unknown";
  }
}
