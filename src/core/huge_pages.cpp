// See huge_pages.h.
#include "granular_drag/core/huge_pages.h"

#include <cstdint>

#if defined(__linux__)
#include <sys/mman.h>
#endif

namespace granular_drag {

namespace {
constexpr std::size_t kHugePage = std::size_t{2} << 20;
constexpr std::size_t kHugeMin = std::size_t{1} << 20;  // smaller blocks: operator new
std::size_t roundUp(std::size_t bytes) { return (bytes + kHugePage - 1) / kHugePage * kHugePage; }
}  // namespace

void* hugeAllocate(std::size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  if (bytes >= kHugeMin) {
    if (bytes > SIZE_MAX - 2 * kHugePage) throw std::bad_alloc();  // roundUp and the slack would wrap
    const std::size_t len = roundUp(bytes);
    // map one huge page more than needed, then unmap the ends that keep the
    // block from starting on a 2 MB boundary
    void* raw = mmap(nullptr, len + kHugePage, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
    if (raw == MAP_FAILED) throw std::bad_alloc();
    const std::uintptr_t a = reinterpret_cast<std::uintptr_t>(raw);
    const std::uintptr_t start = (a + kHugePage - 1) / kHugePage * kHugePage;
    if (start > a) munmap(raw, start - a);
    const std::uintptr_t end = start + len, raw_end = a + len + kHugePage;
    if (raw_end > end) munmap(reinterpret_cast<void*>(end), raw_end - end);
    madvise(reinterpret_cast<void*>(start), len, MADV_HUGEPAGE);  // advice: ordinary pages if refused
    return reinterpret_cast<void*>(start);
  }
#endif
  return ::operator new(bytes);
}

void hugeDeallocate(void* p, std::size_t bytes) noexcept {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  if (bytes >= kHugeMin) {
    munmap(p, roundUp(bytes));
    return;
  }
#endif
  ::operator delete(p);
}

}  // namespace granular_drag
