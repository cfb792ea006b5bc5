// SPDX-License-Identifier: MIT
// SampleArray<T>: a std::vector for arrays of a recording's length (one element per sample,
// megabytes, filled once front to back). Those of 256 KiB or more are mapped on their own and
// offered to the kernel's transparent huge pages (madvise MADV_HUGEPAGE, which Debian's kernels
// honour by default), so that filling 2 MiB costs one page fault instead of 512: on a virtual
// machine a fault costs about 10 µs, more than parsing the CSV rows that fill the page
// (docs/solver.md, "Speed"). Where the kernel has no huge page to give, they are ordinary pages.
// Smaller arrays come from operator new.
#pragma once

#include <cstddef>
#include <new>
#include <vector>

namespace calib::solver {

namespace detail {
// Storage of `bytes` bytes, aligned to at least alignof(std::max_align_t); throws std::bad_alloc.
void* allocate_samples(std::size_t bytes);
// Frees what allocate_samples(bytes) returned.
void free_samples(void* p, std::size_t bytes) noexcept;
}  // namespace detail

template <typename T>
struct SampleAllocator {
  using value_type = T;
  SampleAllocator() = default;
  template <typename U>
  explicit SampleAllocator(const SampleAllocator<U>& /*other*/) noexcept {}
  T* allocate(std::size_t n) {
    if (n > static_cast<std::size_t>(-1) / sizeof(T)) throw std::bad_array_new_length();
    return static_cast<T*>(detail::allocate_samples(n * sizeof(T)));
  }
  void deallocate(T* p, std::size_t n) noexcept { detail::free_samples(p, n * sizeof(T)); }
  friend bool operator==(const SampleAllocator& /*a*/, const SampleAllocator& /*b*/) noexcept { return true; }
};

template <typename T>
using SampleArray = std::vector<T, SampleAllocator<T>>;

}  // namespace calib::solver
