// SPDX-License-Identifier: MIT
#include "calib/solver/sample_array.hpp"

#include <sys/mman.h>

#include <cstdint>

namespace calib::solver::detail {
namespace {

constexpr std::size_t kHugePage = std::size_t{2} << 20;  // x86-64 and arm64 with 4 KiB pages
constexpr std::size_t kMappedFrom = std::size_t{256} << 10;

std::size_t round_up(std::size_t n, std::size_t to) {
  return (n + to - 1) / to * to;
}

}  // namespace

void* allocate_samples(std::size_t bytes) {
  if (bytes < kMappedFrom) return ::operator new(bytes);
  // A huge page needs a 2 MiB-aligned stretch: map one huge page more than needed and give back
  // the unaligned head and the tail.
  const std::size_t length = round_up(bytes, kHugePage);
  if (length < bytes || length + kHugePage < length) throw std::bad_alloc();
  void* map = ::mmap(nullptr, length + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (map == MAP_FAILED) throw std::bad_alloc();
  char* const raw = static_cast<char*>(map);
  const std::size_t head = (kHugePage - reinterpret_cast<std::uintptr_t>(raw) % kHugePage) % kHugePage;
  char* const p = raw + head;
  if (head > 0) ::munmap(raw, head);
  if (const std::size_t tail = kHugePage - head; tail > 0) ::munmap(p + length, tail);
  (void)::madvise(p, length, MADV_HUGEPAGE);  // a hint: without it (or with THP off) the pages are small
  return p;
}

void free_samples(void* p, std::size_t bytes) noexcept {
  if (p == nullptr) return;
  if (bytes < kMappedFrom) {
    ::operator delete(p);
    return;
  }
  ::munmap(p, round_up(bytes, kHugePage));
}

}  // namespace calib::solver::detail
