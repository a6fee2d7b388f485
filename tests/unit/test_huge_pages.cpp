// HugePageAllocator (huge_pages.h): large blocks are their own 2 MB-aligned
// mappings, small ones come from operator new; both hold what is written,
// and a vector grown across the threshold keeps its contents.
#include <gtest/gtest.h>

#include <cstdint>
#include <new>
#include <vector>

#include "granular_drag/core/huge_pages.h"

using namespace granular_drag;

TEST(HugePages, LargeBlocksAreTwoMegabyteAlignedAndHoldTheirContents) {
  for (size_t bytes : {size_t{1} << 20, (size_t{3} << 20) + 8, size_t{5} << 20}) {
    double* p = static_cast<double*>(hugeAllocate(bytes));
    ASSERT_NE(p, nullptr);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % (size_t{2} << 20), 0u) << bytes;
    const size_t n = bytes / sizeof(double);
    for (size_t k = 0; k < n; ++k) p[k] = static_cast<double>(k);
    double sum = 0;
    for (size_t k = 0; k < n; ++k) sum += p[k];
    EXPECT_EQ(sum, 0.5 * static_cast<double>(n) * static_cast<double>(n - 1)) << bytes;
    hugeDeallocate(p, bytes);
  }
}

TEST(HugePages, SmallBlocksAndAVectorGrowingAcrossTheThreshold) {
  void* small = hugeAllocate(4096);
  ASSERT_NE(small, nullptr);
  hugeDeallocate(small, 4096);
  std::vector<double, HugePageAllocator<double>> v;
  for (int k = 0; k < 400000; ++k) v.push_back(k);  // 3.2 MB: small blocks first, then mapped ones
  ASSERT_EQ(v.size(), 400000u);
  for (int k = 0; k < 400000; k += 997) ASSERT_EQ(v[k], k);
  std::vector<double, HugePageAllocator<double>> w(v);  // a copy: its own block
  v.assign(10, 1.0);
  EXPECT_EQ(w[399999], 399999.0);
}

TEST(HugePages, AnImpossibleSizeIsBadAllocNotAWrappedSmallBlock) {
  EXPECT_THROW(hugeAllocate(SIZE_MAX - 10), std::bad_alloc);
  EXPECT_THROW(hugeAllocate(SIZE_MAX / 2), std::bad_alloc);  // mmap refuses it
}
