// compute.mixed_precision (engine.cpp, "Mixed precision") and the cell order
// of the grains (packing.cpp, "Memory locality"): the float kernel is an
// approximation whose error must stay small against the double one, is
// refused where it does not apply, and the packing numbers grains so that
// list neighbours are near in memory.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdlib>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/contact.h"
#include "granular_drag/core/engine.h"

using namespace granular_drag;

TEST(MixedPrecision, RefusedWithThreadsOrSleeping) {
  for (int variant = 0; variant < 2; ++variant) {
    Scene sc;
    sc.compute.mixed_precision = true;
    if (variant == 0) sc.compute.threads = 2;
    else sc.sleep.enabled = true;
    try {
      sc.derive();
      FAIL() << "mixed precision accepted with " << (variant == 0 ? "threads = 2" : "sleep on");
    } catch (const SceneError& e) {
      EXPECT_NE(std::string(e.what()).find("compute.mixed_precision"), std::string::npos) << e.what();
    }
  }
  Scene ok;
  ok.compute.mixed_precision = true;
  EXPECT_NO_THROW(ok.derive());
}

TEST(MixedPrecision, FloatLawAgreesWithDouble) {
  // one evaluation of the law in both arithmetics, sticking and sliding
  const ContactParams cd{1.0, 1.0, 0.03, 0.03, 0.4};
  const ContactParamsT<float> cf{1.0f, 1.0f, 0.03f, 0.03f, 0.4f};
  for (double vt : {1e-4, 0.5}) {
    const PairForce d = contactForce<true>(cd, 1e-3, -2e-3, vt, 1e-4, 0.02);
    const PairForceT<float> f = contactForce<true, float>(cf, 1e-3f, -2e-3f, static_cast<float>(vt), 1e-4f, 0.02f);
    EXPECT_EQ(d.sliding, f.sliding);
    EXPECT_NEAR(f.fn, d.fn, 1e-6 * std::fabs(d.fn));
    EXPECT_NEAR(f.ft, d.ft, 1e-6 * std::fabs(d.ft) + 1e-12);
    EXPECT_NEAR(f.xi, d.xi, 1e-6 * std::fabs(d.xi) + 1e-12);
  }
}

TEST(MixedPrecision, BinaryCollisionRestitution) {
  Scene sc;
  sc.derive();
  const BinaryCollision d = simulateBinaryCollision(sc, 1.0, 1.0, 0.01, 0.0);
  sc.compute.mixed_precision = true;
  const BinaryCollision f = simulateBinaryCollision(sc, 1.0, 1.0, 0.01, 0.0);
  EXPECT_NEAR(f.e_n, d.e_n, 1e-4);
  EXPECT_NEAR(f.t_contact, d.t_contact, 1e-6 + 1e-3 * d.t_contact);
  EXPECT_LT(f.momentum_error, 1e-6);
}

TEST(MixedPrecision, BedRunStaysCloseToDouble) {
  // Over a short run (before chaos amplifies the rounding) the two kernels
  // give the same bed; the ledger stays balanced in float.
  auto run = [](bool mixed) {
    Scene sc;
    sc.grains.n = 1000;
    sc.drag_force = 0.05;
    sc.compute.mixed_precision = mixed;
    Engine e(sc);
    e.enableLedger(true);
    e.step(400);
    return std::make_pair(e.state(), e.energy());
  };
  const auto [sd, ld] = run(false);
  const auto [sf, lf] = run(true);
  double dmax = 0;
  for (int i = 0; i < sd.mobileEnd(); ++i)
    dmax = std::max({dmax, std::fabs(sd.x[i] - sf.x[i]), std::fabs(sd.y[i] - sf.y[i])});
  EXPECT_GT(dmax, 0.0) << "the float kernel was not used";
  EXPECT_LT(dmax, 1e-5);
  EXPECT_NEAR(sf.vx[0], sd.vx[0], 1e-3 * std::fabs(sd.vx[0]) + 1e-7);
  EXPECT_LT(std::fabs(lf.relativeResidual()), 2 * std::fabs(ld.relativeResidual()) + 1e-4);
}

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
