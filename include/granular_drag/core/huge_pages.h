// An allocator for large working arrays: blocks of 1 MB and more are mapped
// on their own, 2 MB aligned and rounded up to whole 2 MB pages, and marked
// MADV_HUGEPAGE, so that the kernel backs them with transparent huge pages
// where it can (THP "madvise" or "always"; otherwise they are ordinary
// pages, as with std::allocator).  Smaller blocks come from operator new.
// Why: a fresh 4 kB page costs a fault at first touch, and in a VM the
// host's backing of it too -- measured here ~4-5 us of *user* time a page
// (a 64 MB probe: 88 ms of user time with 4 kB pages, 1-4 ms madvised), and
// every such page is a TLB entry of its own.  Used for the stress grid's
// fine accumulators and its batch of terms (observables.h), the memory only
// a run with stress adds: in the paper scene's bag run they were ~1200 of
// its ~1600 extra faults (3270 against 1680 with stress off; ~2010 with
// them madvised), and the stress-on run's user CPU fell 0.6 %
// (docs/PERFORMANCE.md, "Stress grid", eighth pass).  With THP "never"
// they are ordinary pages; a 2 MB page is backed whole, so a 1.1 MB block
// costs up to 2 MB of RSS.
#pragma once

#include <cstddef>
#include <new>

namespace granular_drag {

void* hugeAllocate(std::size_t bytes);  // huge_pages.cpp
void hugeDeallocate(void* p, std::size_t bytes) noexcept;

template <class T>
struct HugePageAllocator {
  using value_type = T;
  HugePageAllocator() = default;
  template <class U>
  HugePageAllocator(const HugePageAllocator<U>&) {}
  T* allocate(std::size_t n) { return static_cast<T*>(hugeAllocate(n * sizeof(T))); }
  void deallocate(T* p, std::size_t n) noexcept { hugeDeallocate(p, n * sizeof(T)); }
  // Elements made with no value are default-initialised (left as they are
  // for a double: a vector(n) or resize(n) touches no page), with a value
  // as usual (assign(n, 0.0) zeroes).
  template <class U>
  void construct(U* p) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... A>
  void construct(U* p, A&&... a) {
    ::new (static_cast<void*>(p)) U(static_cast<A&&>(a)...);
  }
  template <class U>
  bool operator==(const HugePageAllocator<U>&) const {
    return true;
  }
  template <class U>
  bool operator!=(const HugePageAllocator<U>&) const {
    return false;
  }
};

}  // namespace granular_drag
