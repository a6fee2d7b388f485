// sleep.enabled: resting grains fall asleep, wake when pushed, the ledger
// stays balanced, and the run is deterministic.
#include <gtest/gtest.h>

#include <cmath>

#include "granular_drag/core/engine.h"

using namespace granular_drag;

namespace {
Scene bed(bool sleep) {
  Scene sc;
  sc.grains.n = 8000;  // a bed large enough that its far part rests
  sc.drag_force = 0.05;
  sc.sleep.enabled = sleep;
  sc.sleep.time = 2.0;
  return sc;
}
}  // namespace

TEST(Sleep, RestingGrainsSleepAndLedgerBalances) {
  Engine e(bed(true));
  e.enableLedger(true);
  e.step(static_cast<int>(100.0 / e.dt()));
  const int n = e.state().n_grains;
  EXPECT_GT(e.sleepingCount(), n / 4);  // most of the bed rests under bottom friction
  EXPECT_LT(e.sleepingCount(), n);      // the intruder's neighbourhood moves
  const EnergyLedger L = e.energy();
  EXPECT_GE(L.dissipated_sleep, 0.0);
  EXPECT_LT(std::fabs(L.relativeResidual()), 2e-3);
  // sleepers do not move and have no velocity
  const State& s = e.state();
  for (int i = 1; i < s.mobileEnd(); ++i)
    if (e.asleep()[i]) {
      ASSERT_EQ(s.vx[i], 0.0);
      ASSERT_EQ(s.w[i], 0.0);
    }
}

TEST(Sleep, PushedSleeperWakes) {
  Engine e(bed(true));
  e.step(static_cast<int>(50.0 / e.dt()));
  int i = -1;
  for (int k = 1; k < e.state().mobileEnd(); ++k)
    if (e.asleep()[k]) {
      i = k;
      break;
    }
  ASSERT_GT(i, 0);
  const double x0 = e.state().x[i];
  e.setExternalForce(i, 0.01, 0.0);  // far above mu_b m g
  e.step(50);
  EXPECT_FALSE(e.asleep()[i]);
  EXPECT_GT(e.state().vx[i], 0.0);
  EXPECT_NE(e.state().x[i], x0);
}

TEST(Sleep, Deterministic) {
  Engine a(bed(true)), b(bed(true));
  a.step(1500);
  b.step(1500);
  EXPECT_EQ(a.stateHash(), b.stateHash());
}

TEST(Sleep, OffByDefaultAndValidated) {
  Scene sc;
  EXPECT_FALSE(sc.sleep.enabled);
  EXPECT_EQ(sc.compute.threads, 1);
  sc.sleep.velocity = -1;
  EXPECT_THROW(sc.validate(), SceneError);
  sc = Scene{};
  sc.compute.threads = 0;
  EXPECT_THROW(sc.validate(), SceneError);
}
