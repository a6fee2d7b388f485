// The cell order of the grains (packing.cpp, "Memory locality"): the packing
// numbers grains so that list neighbours are near in memory.  (The
// compute.mixed_precision tests that lived here went with the option: it was
// measured not to pay, docs/PERFORMANCE.md, and removed.)
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "granular_drag/core/engine.h"

using namespace granular_drag;

TEST(Packing, GrainsNumberedInCellOrder) {
  // List neighbours of a grain sit within about one row of cells in the
  // index space (a random numbering would put them N/3 apart on average).
  Scene sc;
  sc.grains.n = 6000;
  Engine e(sc);
  const State& s = e.state();
  const NeighborList& nl = e.neighbors();
  double sum = 0;
  long pairs = 0;
  for (int i = 1; i < s.mobileEnd(); ++i)
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const int j = nl.nbr[k];
      if (j < 1 || j >= s.mobileEnd()) continue;
      sum += std::abs(i - j);
      ++pairs;
    }
  ASSERT_GT(pairs, 1000);
  const double mean = sum / pairs;
  const double row = s.Lx / std::max(sc.derived.d_small, sc.derived.d_large);  // cells per row
  EXPECT_LT(mean, 1.5 * row) << "mean index distance " << mean << ", cells per row " << row;
  EXPECT_LT(mean, 0.05 * sc.grains.n);
}
