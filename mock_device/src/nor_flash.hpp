// SPDX-License-Identifier: MIT
// Simulated NOR flash: the medium the firmware calibration store (cal_store.c) runs on.
//
// Models what real NOR does and what a power cut does to it: erase sets a 4 KiB sector to
// 0xFF, program can only clear bits (result = old & data) and must be aligned to the
// program unit. A power cut can be armed at the N-th program/erase operation; that
// operation is then torn (not applied, only one of its bit changes applied, or all but one
// applied), the on_cut hook runs (the mock binary _exit()s there) and every later
// operation fails, as nothing reaches a flash whose power is gone.
// Optionally backed by a file (written through on every operation, created erased).
#pragma once

#include <cstddef>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <memory>
#include <span>
#include <string_view>
#include <vector>

#include "cal_store.h"
#include "calib/result.hpp"

namespace calib::mock {

enum class TornMode { kNone, kOneBit, kAllButOneBit };

Result<TornMode> parse_torn_mode(std::string_view text);
std::string_view torn_mode_name(TornMode mode) noexcept;

class NorFlash {
 public:
  static constexpr std::uint32_t kSectorSize = 4096;

  NorFlash(std::size_t size_bytes, std::uint32_t program_unit);
  ~NorFlash();
  NorFlash(const NorFlash&) = delete;
  NorFlash& operator=(const NorFlash&) = delete;

  // Opens (or creates, erased) a flash image file of size_bytes.
  static Result<std::unique_ptr<NorFlash>> open_file(const std::filesystem::path& path, std::size_t size_bytes,
                                                     std::uint32_t program_unit);

  // The op_number-th program/erase operation (1-based, counted over the object's life)
  // is torn as `mode`, then on_cut() runs; later operations fail.
  void arm_power_cut(std::uint64_t op_number, TornMode mode, std::function<void()> on_cut);

  // The cal_flash view for cal_store_init (ctx = this).
  cal_flash c_flash() noexcept;

  std::uint64_t ops() const noexcept { return ops_; }
  bool power_lost() const noexcept { return dead_; }
  std::span<const std::uint8_t> image() const noexcept { return image_; }
  std::uint32_t program_unit() const noexcept { return unit_; }

  int read(std::uint32_t addr, std::uint8_t* out, std::uint32_t len) noexcept;
  int program(std::uint32_t addr, const std::uint8_t* data, std::uint32_t len) noexcept;
  int erase_sector(std::uint32_t addr) noexcept;

 private:
  bool begin_op() noexcept;  // counts the operation; false: power already lost
  // Applies the change old→target to [addr, addr+len); torn: as armed, then power is lost.
  void apply(std::uint32_t addr, const std::uint8_t* target, std::uint32_t len, bool torn);
  void write_through(std::uint32_t addr, std::uint32_t len) noexcept;

  std::vector<std::uint8_t> image_;
  std::uint32_t unit_;
  std::uint64_t ops_ = 0;
  std::uint64_t cut_at_ = 0;  // 0: not armed
  TornMode torn_ = TornMode::kNone;
  std::function<void()> on_cut_;
  bool dead_ = false;
  bool io_failed_ = false;  // a write-through to the backing file failed
  int fd_ = -1;
};

}  // namespace calib::mock
