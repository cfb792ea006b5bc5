// SPDX-License-Identifier: MIT
// Simulated NOR flash with power-cut / torn-operation injection (see nor_flash.hpp).
#include "nor_flash.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

#include "calib/errno_text.hpp"

namespace calib::mock {

Result<TornMode> parse_torn_mode(std::string_view text) {
  if (text == "none") return TornMode::kNone;
  if (text == "one-bit") return TornMode::kOneBit;
  if (text == "all-but-one-bit") return TornMode::kAllButOneBit;
  return fail(ErrorCode::kInvalidArgument, "torn mode must be none|one-bit|all-but-one-bit");
}

std::string_view torn_mode_name(TornMode mode) noexcept {
  switch (mode) {
    case TornMode::kNone:
      return "none";
    case TornMode::kOneBit:
      return "one-bit";
    case TornMode::kAllButOneBit:
      return "all-but-one-bit";
  }
  return "?";
}

NorFlash::NorFlash(std::size_t size_bytes, std::uint32_t program_unit)
    : image_(size_bytes, 0xFF), unit_(program_unit) {}

NorFlash::~NorFlash() {
  if (fd_ >= 0) ::close(fd_);
}

Result<std::unique_ptr<NorFlash>> NorFlash::open_file(const std::filesystem::path& path, std::size_t size_bytes,
                                                      std::uint32_t program_unit) {
  auto flash = std::make_unique<NorFlash>(size_bytes, program_unit);
  const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
  if (fd < 0) return fail(ErrorCode::kIo, "open " + path.string() + ": " + calib::errno_message(errno));
  flash->fd_ = fd;
  struct stat st {};
  if (::fstat(fd, &st) != 0) return fail(ErrorCode::kIo, "fstat: " + std::string(calib::errno_message(errno)));
  if (st.st_size == 0) {
    flash->write_through(0, static_cast<std::uint32_t>(size_bytes));  // new file: erased state
  } else if (static_cast<std::size_t>(st.st_size) != size_bytes) {
    return fail(ErrorCode::kInvalidArgument, path.string() + ": flash image has " + std::to_string(st.st_size) +
                                                 " bytes, expected " + std::to_string(size_bytes));
  } else {
    std::size_t got = 0;
    while (got < size_bytes) {
      const ssize_t n = ::pread(fd, flash->image_.data() + got, size_bytes - got, static_cast<off_t>(got));
      if (n <= 0) return fail(ErrorCode::kIo, "read " + path.string());
      got += static_cast<std::size_t>(n);
    }
  }
  return flash;
}

void NorFlash::arm_power_cut(std::uint64_t op_number, TornMode mode, std::function<void()> on_cut) {
  cut_at_ = op_number;
  torn_ = mode;
  on_cut_ = std::move(on_cut);
}

cal_flash NorFlash::c_flash() noexcept {
  cal_flash f{};
  f.ctx = this;
  f.read = [](void* ctx, std::uint32_t a, std::uint8_t* o, std::uint32_t n) {
    return static_cast<NorFlash*>(ctx)->read(a, o, n);
  };
  f.program = [](void* ctx, std::uint32_t a, const std::uint8_t* d, std::uint32_t n) {
    return static_cast<NorFlash*>(ctx)->program(a, d, n);
  };
  f.erase_sector = [](void* ctx, std::uint32_t a) { return static_cast<NorFlash*>(ctx)->erase_sector(a); };
  f.sector_size = kSectorSize;
  f.program_unit = unit_;
  return f;
}

int NorFlash::read(std::uint32_t addr, std::uint8_t* out, std::uint32_t len) noexcept {
  if (dead_ || static_cast<std::size_t>(addr) + len > image_.size()) return -1;
  std::memcpy(out, image_.data() + addr, len);
  return 0;
}

bool NorFlash::begin_op() noexcept {
  if (dead_) return false;
  ++ops_;
  return true;
}

int NorFlash::program(std::uint32_t addr, const std::uint8_t* data, std::uint32_t len) noexcept {
  if (!begin_op()) return -1;
  if (addr % unit_ != 0 || len % unit_ != 0 || static_cast<std::size_t>(addr) + len > image_.size()) {
    return -1;
  }
  std::vector<std::uint8_t> target(len);
  for (std::uint32_t i = 0; i < len; ++i) target[i] = image_[addr + i] & data[i];
  apply(addr, target.data(), len, ops_ == cut_at_);
  return dead_ || io_failed_ ? -1 : 0;
}

int NorFlash::erase_sector(std::uint32_t addr) noexcept {
  if (!begin_op()) return -1;
  const std::uint32_t base = addr / kSectorSize * kSectorSize;
  if (static_cast<std::size_t>(base) + kSectorSize > image_.size()) return -1;
  const std::vector<std::uint8_t> target(kSectorSize, 0xFF);
  apply(base, target.data(), kSectorSize, ops_ == cut_at_);
  return dead_ || io_failed_ ? -1 : 0;
}

void NorFlash::apply(std::uint32_t addr, const std::uint8_t* target, std::uint32_t len, bool torn) {
  if (!torn) {
    std::memcpy(image_.data() + addr, target, len);
    write_through(addr, len);
    return;
  }
  // Count the bits this operation changes; the torn modes apply one / all but one of them
  // (the middle one, so the choice is deterministic).
  std::uint64_t changing = 0;
  for (std::uint32_t i = 0; i < len; ++i) {
    changing += static_cast<std::uint64_t>(__builtin_popcount(image_[addr + i] ^ target[i]));
  }
  const std::uint64_t pick = changing / 2;
  std::uint64_t index = 0;
  for (std::uint32_t i = 0; i < len && torn_ != TornMode::kNone; ++i) {
    const std::uint8_t diff = image_[addr + i] ^ target[i];
    for (int bit = 0; bit < 8; ++bit) {
      if ((diff & (1u << bit)) == 0) continue;
      const bool chosen = index == pick;
      const bool do_flip = torn_ == TornMode::kOneBit ? chosen : !chosen;
      if (do_flip) image_[addr + i] ^= static_cast<std::uint8_t>(1u << bit);
      ++index;
    }
  }
  write_through(addr, len);
  dead_ = true;
  if (on_cut_) on_cut_();
}

void NorFlash::write_through(std::uint32_t addr, std::uint32_t len) noexcept {
  if (fd_ < 0) return;
  std::uint32_t done = 0;
  while (done < len) {
    const ssize_t n = ::pwrite(fd_, image_.data() + addr + done, len - done, static_cast<off_t>(addr + done));
    if (n <= 0) {
      io_failed_ = true;  // reported as a failed operation by program()/erase_sector()
      return;
    }
    done += static_cast<std::uint32_t>(n);
  }
}

}  // namespace calib::mock
