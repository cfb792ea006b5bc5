/* SPDX-License-Identifier: MIT */
/* Two-slot, power-loss-safe calibration storage on NOR flash.
 *
 * Problem: a device must keep a usable calibration record across power cuts that can
 * strike at any flash operation, including in the middle of one (a torn program or a
 * torn erase). NOR flash only clears bits when programming and only sets them (to 0xFF
 * bytes) by erasing a whole sector, so a record cannot be rewritten in place.
 *
 * Solution (full argument in proto/wire/flash-storage.md): two slots, each in its own
 * sector. A slot holds the serialized record (cal_record_serialize) padded to the program
 * unit, followed by a "valid" marker word in its own program unit. An update erases the
 * inactive slot (the one NOT holding the highest valid generation), blank-checks it,
 * programs the record, reads it back byte-exact, and only then programs the marker.
 * Boot picks the highest generation among slots whose marker is exact and whose record
 * parses (magic, version, CRC-32C, values). The only valid record is never erased or
 * invalidated, so after a cut at any point load() returns exactly the old or exactly the
 * new record.
 *
 * Freestanding C11: no heap, no libc I/O; the flash is reached only through the
 * function pointers in cal_flash. */
#ifndef CALIB_PROTO_CAL_STORE_H
#define CALIB_PROTO_CAL_STORE_H

#include <stdint.h>

#include "calib/proto/cal_record.h"

#ifdef __cplusplus
extern "C" {
#endif

#define CAL_STORE_SLOTS 2u
#define CAL_STORE_NO_SLOT 0xFFu
/* Marker word, little-endian bytes "VLD1". Neither erased (0xFFFFFFFF) nor zero, so
 * neither an erased nor a fully-cleared unit can pass for it. */
#define CAL_STORE_VALID_MARKER 0x31444C56u
#define CAL_STORE_MAX_PROGRAM_UNIT 256u

/* Abstract NOR flash. Every callback returns 0 on success, non-zero on failure.
 * program() may only clear bits (the result is old & data); erase_sector() sets the
 * whole sector containing addr to 0xFF. program() is called with addr and len both
 * multiples of program_unit and len == program_unit. */
typedef struct cal_flash {  // NOLINT(readability-identifier-naming): C names of the firmware ABI
  void* ctx;
  int (*read)(void* ctx, uint32_t addr, uint8_t* out, uint32_t len);
  int (*program)(void* ctx, uint32_t addr, const uint8_t* data, uint32_t len);
  int (*erase_sector)(void* ctx, uint32_t addr);
  uint32_t sector_size;  /* bytes, e.g. 4096 */
  uint32_t program_unit; /* bytes, power of two, 1..CAL_STORE_MAX_PROGRAM_UNIT */
} cal_flash;

typedef struct cal_store {  // NOLINT(readability-identifier-naming): C names of the firmware ABI
  cal_flash flash;
  uint32_t slot_addr[CAL_STORE_SLOTS]; /* sector-aligned, in different sectors */
} cal_store;

/* What load() found. */
typedef struct cal_store_state {             // NOLINT(readability-identifier-naming): C names of the firmware ABI
  uint8_t active_slot;                       /* CAL_STORE_NO_SLOT when none is valid */
  uint32_t generation;                       /* of the active record, 0 when none */
  uint8_t slot_valid[CAL_STORE_SLOTS];       /* 1 when marker exact and record parses */
  uint32_t slot_generation[CAL_STORE_SLOTS]; /* 0 unless valid */
  cal_record record;                         /* the active record, when any */
} cal_store_state;

enum cal_store_status {
  CAL_STORE_OK = 0,
  CAL_STORE_EMPTY = 1,           /* load: no valid record (factory state) */
  CAL_STORE_ERR_CONFIG = -1,     /* bad geometry or slot addresses */
  CAL_STORE_ERR_IO = -2,         /* a flash callback failed */
  CAL_STORE_ERR_VERIFY = -3,     /* erase blank-check or program read-back mismatch */
  CAL_STORE_ERR_GENERATION = -4, /* new generation not greater than the current one */
  CAL_STORE_ERR_RECORD = -5      /* the record does not survive serialize/parse */
};

/* Offset of the marker unit inside a slot: CAL_RECORD_SIZE rounded up to the unit. */
uint32_t cal_store_marker_offset(uint32_t program_unit);

/* Validates the geometry and fills *store. */
int cal_store_init(cal_store* store, const cal_flash* flash, uint32_t slot0_addr, uint32_t slot1_addr);

/* Boot: finds the highest valid generation. Returns CAL_STORE_OK (state->record set),
 * CAL_STORE_EMPTY, or CAL_STORE_ERR_IO. Reads only. */
int cal_store_load(const cal_store* store, cal_store_state* state);

/* Writes rec into the inactive slot (erase, blank-check, program, read back, program
 * marker, read back marker). rec->generation must exceed the current active generation.
 * On any error the previously active record stays the one load() returns. */
int cal_store_update(cal_store* store, const cal_record* rec);

/* Drops the active record, which must have generation `generation`, so that load() returns
 * the other slot's record (the one that was active before the last update) or, when that
 * slot holds no valid record, nothing (factory state). Only the active slot's marker unit
 * is programmed to all zeros (bits are only cleared, no erase), so after a cut at any point
 * load() returns exactly the dropped record or exactly the previous state. Returns
 * CAL_STORE_OK, CAL_STORE_ERR_GENERATION (no active record or another generation is
 * active), CAL_STORE_ERR_IO or CAL_STORE_ERR_VERIFY (the marker did not read back zero). */
int cal_store_revert(cal_store* store, uint32_t generation);

const char* cal_store_status_name(int status);

#ifdef __cplusplus
}
#endif
#endif
