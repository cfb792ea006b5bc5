// SPDX-License-Identifier: MIT
// Tests of the two-slot flash store (proto/firmware/cal_store.c) over the simulated NOR
// flash: a power cut at every operation of an update, for every torn mode, program unit
// and prior state, must leave exactly the old or exactly the new record loadable.
#include "cal_store.h"

#include <gtest/gtest.h>

#include <array>
#include <cstring>
#include <optional>
#include <vector>

#include "nor_flash.hpp"

namespace calib::mock {
namespace {

constexpr std::size_t kFlashBytes = 2 * NorFlash::kSectorSize;

cal_record make_record(std::uint32_t generation) {
  cal_record r{};
  r.generation = generation;
  r.model_id = CAL_MODEL_M9;
  for (int i = 0; i < 9; ++i)
    r.matrix[i] = (i % 4 == 0) ? 0.0047F + 1e-6F * static_cast<float>(generation) : 1e-5F * static_cast<float>(i);
  for (int i = 0; i < 3; ++i) r.bias[i] = 10.0F * static_cast<float>(i + 1) + static_cast<float>(generation);
  r.ref_temp_c = 25.0F;
  r.g_mps2 = 9.80665F;
  r.calibrated_unix_s = 1'700'000'000ULL + generation;
  return r;
}

std::array<std::uint8_t, CAL_RECORD_SIZE> bytes_of(const cal_record& r) {
  std::array<std::uint8_t, CAL_RECORD_SIZE> b{};
  cal_record_serialize(&r, b.data());
  return b;
}

cal_store make_store(NorFlash& flash) {
  cal_store store{};
  const cal_flash f = flash.c_flash();
  EXPECT_EQ(cal_store_init(&store, &f, 0, NorFlash::kSectorSize), CAL_STORE_OK);
  return store;
}

// "Reboots": a fresh flash object holding the same bits, then load().
std::optional<cal_record> reboot_and_load(const NorFlash& flash, std::uint32_t unit) {
  NorFlash fresh(kFlashBytes, unit);
  std::vector<std::uint8_t> image(flash.image().begin(), flash.image().end());
  cal_flash f = fresh.c_flash();
  // Copy the bits in through the raw image (program can only clear bits, which is what
  // an erased fresh flash needs to reach any image).
  for (std::uint32_t a = 0; a < kFlashBytes; a += unit) f.program(f.ctx, a, image.data() + a, unit);
  cal_store store = make_store(fresh);
  cal_store_state st{};
  const int r = cal_store_load(&store, &st);
  EXPECT_TRUE(r == CAL_STORE_OK || r == CAL_STORE_EMPTY) << cal_store_status_name(r);
  if (r != CAL_STORE_OK) return std::nullopt;
  return st.record;
}

enum class Prior { kEmpty, kOneValid, kTwoValid };

// Brings a fresh flash into the prior state; returns the generation of its active record (0: none).
std::uint32_t prepare(NorFlash& flash, Prior prior) {
  cal_store store = make_store(flash);
  std::uint32_t gen = 0;
  const int updates = prior == Prior::kEmpty ? 0 : prior == Prior::kOneValid ? 1 : 2;
  for (int i = 0; i < updates; ++i) {
    const cal_record r = make_record(++gen);
    EXPECT_EQ(cal_store_update(&store, &r), CAL_STORE_OK);
  }
  return gen;
}

struct Case {
  std::uint32_t unit;
  Prior prior;
  TornMode torn;
};

class PowerCutTest : public ::testing::TestWithParam<Case> {};

TEST_P(PowerCutTest, EveryCutPointLeavesOldOrNewNeverMix) {
  const Case c = GetParam();
  // Dry run: how many operations does the update take?
  std::uint64_t ops_in_update = 0;
  {
    NorFlash flash(kFlashBytes, c.unit);
    const std::uint32_t gen = prepare(flash, c.prior);
    cal_store store = make_store(flash);
    const std::uint64_t before = flash.ops();
    const cal_record next = make_record(gen + 1);
    ASSERT_EQ(cal_store_update(&store, &next), CAL_STORE_OK);
    ops_in_update = flash.ops() - before;
    // erase + record units + marker units
    const std::uint32_t marker_units = (4 + c.unit - 1) / c.unit;
    ASSERT_EQ(ops_in_update, 1 + cal_store_marker_offset(c.unit) / c.unit + marker_units);
  }
  int saw_old = 0;
  int saw_new = 0;
  for (std::uint64_t n = 1; n <= ops_in_update + 1; ++n) {
    NorFlash flash(kFlashBytes, c.unit);
    const std::uint32_t gen = prepare(flash, c.prior);
    cal_store store = make_store(flash);
    bool cut = false;
    flash.arm_power_cut(flash.ops() + n, c.torn, [&] { cut = true; });
    const cal_record old_rec = make_record(gen);
    const cal_record new_rec = make_record(gen + 1);
    const int r = cal_store_update(&store, &new_rec);
    EXPECT_EQ(cut, n <= ops_in_update) << "n=" << n;
    EXPECT_EQ(r == CAL_STORE_OK, !cut) << "n=" << n << " " << cal_store_status_name(r);

    const std::optional<cal_record> loaded = reboot_and_load(flash, c.unit);
    if (gen > 0) {
      ASSERT_TRUE(loaded.has_value()) << "lost every record at op " << n;
    }
    if (loaded) {
      const auto got = bytes_of(*loaded);
      const bool is_old = gen > 0 && got == bytes_of(old_rec);
      const bool is_new = got == bytes_of(new_rec);
      ASSERT_TRUE(is_old || is_new) << "mixed record at op " << n;
      saw_old += is_old ? 1 : 0;
      saw_new += is_new ? 1 : 0;
    }
    if (n == ops_in_update + 1) {
      EXPECT_TRUE(loaded && loaded->generation == gen + 1) << "completed update not loaded";
    }
  }
  // A cut before the marker is complete must keep the old record (never the new one early).
  if (c.prior != Prior::kEmpty) {
    EXPECT_GE(saw_old, static_cast<int>(ops_in_update) - 1);
  }
  EXPECT_GE(saw_new, 1);
}

std::vector<Case> all_cases() {
  std::vector<Case> cases;
  for (std::uint32_t unit : {1U, 4U, 16U, 256U}) {
    for (Prior p : {Prior::kEmpty, Prior::kOneValid, Prior::kTwoValid}) {
      for (TornMode t : {TornMode::kNone, TornMode::kOneBit, TornMode::kAllButOneBit}) {
        cases.push_back({unit, p, t});
      }
    }
  }
  return cases;
}

std::string case_name(const ::testing::TestParamInfo<Case>& info) {
  static const char* const kPrior[] = {"empty", "one_valid", "two_valid"};
  std::string torn(torn_mode_name(info.param.torn));
  for (char& ch : torn) ch = ch == '-' ? '_' : ch;
  return "unit" + std::to_string(info.param.unit) + "_" + kPrior[static_cast<int>(info.param.prior)] + "_" + torn;
}

INSTANTIATE_TEST_SUITE_P(AllCutPoints, PowerCutTest, ::testing::ValuesIn(all_cases()), case_name);

TEST(CalStore, RepeatedUpdatesWithCutsKeepGenerationsMonotonic) {
  for (std::uint32_t unit : {1U, 16U}) {
    NorFlash image_holder(kFlashBytes, unit);
    std::vector<std::uint8_t> image(image_holder.image().begin(), image_holder.image().end());
    std::uint32_t last_loaded = 0;
    std::uint32_t next_gen = 1;
    for (int round = 0; round < 60; ++round) {
      NorFlash flash(kFlashBytes, unit);
      cal_flash f = flash.c_flash();
      for (std::uint32_t a = 0; a < kFlashBytes; a += unit) f.program(f.ctx, a, image.data() + a, unit);
      const std::uint64_t base_ops = flash.ops();
      if (round % 3 != 2) {  // two of three rounds are cut at a varying operation
        const auto modes = std::array{TornMode::kNone, TornMode::kOneBit, TornMode::kAllButOneBit};
        flash.arm_power_cut(base_ops + 1 + static_cast<std::uint64_t>(round * 7) % 40,
                            modes[static_cast<std::size_t>(round) % 3], [] {});
      }
      cal_store store = make_store(flash);
      cal_store_state st{};
      const int lr = cal_store_load(&store, &st);
      ASSERT_TRUE(lr == CAL_STORE_OK || lr == CAL_STORE_EMPTY);
      ASSERT_GE(st.generation, last_loaded) << "generation went backwards";
      last_loaded = st.generation;
      if (st.generation > 0) {
        const cal_record stale = make_record(st.generation);
        EXPECT_EQ(cal_store_update(&store, &stale), CAL_STORE_ERR_GENERATION);
      }
      next_gen = std::max(next_gen, st.generation + 1);
      const cal_record rec = make_record(next_gen++);
      cal_store_update(&store, &rec);
      image.assign(flash.image().begin(), flash.image().end());
    }
    EXPECT_GT(last_loaded, 10U);
  }
}

TEST(CalStore, EmptyFlashLoadsNothingAndRejectsGenerationZero) {
  NorFlash flash(kFlashBytes, 4);
  cal_store store = make_store(flash);
  cal_store_state st{};
  EXPECT_EQ(cal_store_load(&store, &st), CAL_STORE_EMPTY);
  EXPECT_EQ(st.active_slot, CAL_STORE_NO_SLOT);
  const cal_record zero = make_record(0);
  EXPECT_EQ(cal_store_update(&store, &zero), CAL_STORE_ERR_GENERATION);
  EXPECT_EQ(flash.ops(), 0U) << "a refused update must not touch flash";
}

TEST(CalStore, AlternatesSlotsAndNeverTouchesTheActiveOne) {
  NorFlash flash(kFlashBytes, 16);
  cal_store store = make_store(flash);
  for (std::uint32_t gen = 1; gen <= 5; ++gen) {
    cal_store_state before{};
    cal_store_load(&store, &before);
    std::vector<std::uint8_t> active_sector;
    if (before.active_slot != CAL_STORE_NO_SLOT) {
      const auto img = flash.image();
      const std::size_t off = before.active_slot * NorFlash::kSectorSize;
      active_sector.assign(img.begin() + static_cast<std::ptrdiff_t>(off),
                           img.begin() + static_cast<std::ptrdiff_t>(off + NorFlash::kSectorSize));
    }
    const cal_record r = make_record(gen);
    ASSERT_EQ(cal_store_update(&store, &r), CAL_STORE_OK);
    cal_store_state after{};
    ASSERT_EQ(cal_store_load(&store, &after), CAL_STORE_OK);
    EXPECT_EQ(after.generation, gen);
    if (before.active_slot != CAL_STORE_NO_SLOT) {
      EXPECT_NE(after.active_slot, before.active_slot);
      const auto img = flash.image();
      const std::size_t off = before.active_slot * NorFlash::kSectorSize;
      EXPECT_TRUE(
          std::equal(active_sector.begin(), active_sector.end(), img.begin() + static_cast<std::ptrdiff_t>(off)));
      EXPECT_TRUE(after.slot_valid[0] && after.slot_valid[1]);
    }
  }
}

// A flash that silently loses a bit while programming: read-back must catch it and the
// marker must not be written.
struct StuckBitFlash {
  NorFlash* inner;
  static int program(void* ctx, std::uint32_t a, const std::uint8_t* d, std::uint32_t n) {
    std::vector<std::uint8_t> bad(d, d + n);
    if (a % NorFlash::kSectorSize == 8) bad[0] = static_cast<std::uint8_t>(bad[0] | 0x01U);  // generation byte stays 1
    return static_cast<StuckBitFlash*>(ctx)->inner->program(a, bad.data(), n);
  }
};

TEST(CalStore, ReadBackMismatchAbortsBeforeTheMarker) {
  NorFlash flash(kFlashBytes, 4);
  cal_store good = make_store(flash);
  const cal_record first = make_record(2);
  ASSERT_EQ(cal_store_update(&good, &first), CAL_STORE_OK);

  StuckBitFlash wrapper{&flash};
  cal_flash f = flash.c_flash();
  f.ctx = &wrapper;
  f.read = [](void* ctx, std::uint32_t a, std::uint8_t* o, std::uint32_t n) {
    return static_cast<StuckBitFlash*>(ctx)->inner->read(a, o, n);
  };
  f.erase_sector = [](void* ctx, std::uint32_t a) { return static_cast<StuckBitFlash*>(ctx)->inner->erase_sector(a); };
  f.program = &StuckBitFlash::program;
  cal_store bad{};
  ASSERT_EQ(cal_store_init(&bad, &f, 0, NorFlash::kSectorSize), CAL_STORE_OK);
  const cal_record second = make_record(4);  // its generation byte is programmed as 0x05
  EXPECT_EQ(cal_store_update(&bad, &second), CAL_STORE_ERR_VERIFY);
  cal_store_state st{};
  ASSERT_EQ(cal_store_load(&good, &st), CAL_STORE_OK);
  EXPECT_EQ(bytes_of(st.record), bytes_of(first));
}

TEST(CalStore, RejectsBadGeometry) {
  NorFlash flash(kFlashBytes, 4);
  cal_flash f = flash.c_flash();
  cal_store s{};
  EXPECT_EQ(cal_store_init(&s, &f, 0, 0), CAL_STORE_ERR_CONFIG);    // same sector
  EXPECT_EQ(cal_store_init(&s, &f, 0, 100), CAL_STORE_ERR_CONFIG);  // unaligned
  f.program_unit = 3;
  EXPECT_EQ(cal_store_init(&s, &f, 0, NorFlash::kSectorSize), CAL_STORE_ERR_CONFIG);
  f.program_unit = 512;
  EXPECT_EQ(cal_store_init(&s, &f, 0, NorFlash::kSectorSize), CAL_STORE_ERR_CONFIG);
}

TEST(CalStore, RefusesARecordThatWouldNotParse) {
  NorFlash flash(kFlashBytes, 4);
  cal_store store = make_store(flash);
  cal_record r = make_record(1);
  r.model_id = 999;
  EXPECT_EQ(cal_store_update(&store, &r), CAL_STORE_ERR_RECORD);
  EXPECT_EQ(flash.ops(), 0U);
}

// CAL_REVERT: a power cut at every operation of a revert (every torn mode and program unit)
// leaves exactly the dropped record or exactly the previous state (the older record, or
// nothing when the dropped record was the only one); a completed revert exposes the
// previous record byte for byte, and the next update writes the dropped slot.
TEST(CalStore, RevertAtEveryCutPointLeavesDroppedOrPrevious) {
  for (const std::uint32_t unit : {1U, 4U, 16U, 256U}) {
    for (const TornMode torn : {TornMode::kNone, TornMode::kOneBit, TornMode::kAllButOneBit}) {
      for (const Prior prior : {Prior::kOneValid, Prior::kTwoValid}) {
        const std::uint32_t marker_units = (4 + unit - 1) / unit;
        for (std::uint64_t n = 1; n <= marker_units + 1; ++n) {
          NorFlash flash(kFlashBytes, unit);
          const std::uint32_t gen = prepare(flash, prior);
          cal_store store = make_store(flash);
          bool cut = false;
          flash.arm_power_cut(flash.ops() + n, torn, [&] { cut = true; });
          const int r = cal_store_revert(&store, gen);
          EXPECT_EQ(r == CAL_STORE_OK, !cut) << "unit " << unit << " op " << n << " " << cal_store_status_name(r);
          const std::optional<cal_record> loaded = reboot_and_load(flash, unit);
          const bool is_dropped = loaded && bytes_of(*loaded) == bytes_of(make_record(gen));
          const bool is_previous = gen == 1 ? !loaded : loaded && bytes_of(*loaded) == bytes_of(make_record(gen - 1));
          EXPECT_TRUE(is_dropped || is_previous) << "unit " << unit << " op " << n;
          if (!cut) {
            EXPECT_TRUE(is_previous) << "completed revert, unit " << unit;
          }
        }
      }
    }
  }
  // After a revert the next update writes the dropped slot and the previous record stays.
  NorFlash flash(kFlashBytes, 16);
  const std::uint32_t gen = prepare(flash, Prior::kTwoValid);
  cal_store store = make_store(flash);
  EXPECT_EQ(cal_store_revert(&store, gen - 1), CAL_STORE_ERR_GENERATION);  // not the active one
  ASSERT_EQ(cal_store_revert(&store, gen), CAL_STORE_OK);
  EXPECT_EQ(cal_store_revert(&store, gen), CAL_STORE_ERR_GENERATION);  // a repeat changes nothing
  const cal_record again = make_record(gen);
  ASSERT_EQ(cal_store_update(&store, &again), CAL_STORE_OK);
  cal_store_state st{};
  ASSERT_EQ(cal_store_load(&store, &st), CAL_STORE_OK);
  EXPECT_EQ(st.generation, gen);
  EXPECT_EQ(st.slot_generation[0] + st.slot_generation[1], gen + gen - 1);
}

}  // namespace
}  // namespace calib::mock
