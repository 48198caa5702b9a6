// An allocator for the geometry's large arrays (the land raster, the grids' nodes and tables,
// the land flags' row index): blocks of kHugePageMinBytes or more are aligned to 2 MiB and
// advised as transparent huge pages (madvise MADV_HUGEPAGE), so that first touching them costs
// one page fault per 2 MiB instead of one per 4 KiB. A first request touches ~12 MB of fresh
// geometry (Upolu -> Moorea at d_n 10), and on the 2-vCPU VM of bench/RESULTS.md a 4 KiB fault
// cost 10-40 us: filling the 5.3 MB raster took 58-68 ms in 4 KiB pages and 0.2 ms in huge
// pages (docs/lattice.md, "The first request"). From 256 KiB up a block goes in huge pages: one
// fault and 2 MiB zeroed by the kernel (~0.25 ms) against 64+ faults (~0.8 ms or more; 545 KiB
// took 1.7 ms in 4 KiB pages there). Smaller blocks, and systems without
// MADV_HUGEPAGE (or where the kernel declines the advice), behave as operator new. Stateless,
// so containers using it compare and swap as with std::allocator.
#pragma once

#include <cstddef>
#include <cstdlib>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace wxroute {

inline constexpr size_t kHugePageBytes = size_t{2} << 20;
inline constexpr size_t kHugePageMinBytes = size_t{256} << 10;

template <typename T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <typename U>
  HugePageAllocator(const HugePageAllocator<U>&) {}  // NOLINT: rebinding, as std::allocator

  T* allocate(size_t n) {
    if (n > size_t(-1) / sizeof(T)) throw std::bad_array_new_length();
    const size_t bytes = n * sizeof(T);
    if (bytes < kHugePageMinBytes) return static_cast<T*>(::operator new(bytes));
    const size_t rounded = (bytes + kHugePageBytes - 1) / kHugePageBytes * kHugePageBytes;
    void* p = std::aligned_alloc(kHugePageBytes, rounded);
    if (p == nullptr) throw std::bad_alloc();
#if defined(__linux__) && defined(MADV_HUGEPAGE)
    madvise(p, rounded, MADV_HUGEPAGE);  // advice only: on failure the pages are 4 KiB ones
#endif
    return static_cast<T*>(p);
  }
  void deallocate(T* p, size_t n) {
    if (n * sizeof(T) < kHugePageMinBytes) {
      ::operator delete(p);
    } else {
      std::free(p);
    }
  }
  template <typename U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
};

}  // namespace wxroute
