// compute.threads: the step on several cores gives bitwise the serial result
// (forces.cpp, "The buffered kernel"), with and without the ledger, with
// sleeping, and in velocity mode.
#include <gtest/gtest.h>

#include "granular_drag/core/engine.h"

using namespace granular_drag;

namespace {
struct ThreadRun {
  uint64_t hash;
  EnergyLedger ledger;
  size_t contacts;
};
ThreadRun runScene(int threads, bool ledger, bool sleep, DriveMode mode, int steps) {
  Scene sc;
  sc.grains.n = 1500;
  sc.drag_force = 0.05;
  sc.compute.threads = threads;
  sc.sleep.enabled = sleep;
  sc.sleep.time = 2.0;
  Engine e(sc);
  e.enableLedger(ledger);
  if (mode == DriveMode::Velocity) e.command(DriveMode::Velocity, 0.02);
  e.step(steps, true);
  return {e.stateHash(), e.energy(), e.contacts().size()};
}
}  // namespace

TEST(Threads, StateHashIndependentOfThreadCount) {
  const ThreadRun a = runScene(1, false, false, DriveMode::Force, 4000);
  for (int t : {2, 3}) {
    const ThreadRun b = runScene(t, false, false, DriveMode::Force, 4000);
    EXPECT_EQ(a.hash, b.hash) << t << " threads";
    EXPECT_EQ(a.contacts, b.contacts);
  }
}

TEST(Threads, LedgerBitwiseIndependentOfThreadCount) {
  const ThreadRun a = runScene(1, true, false, DriveMode::Velocity, 3000);
  const ThreadRun b = runScene(2, true, false, DriveMode::Velocity, 3000);
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.ledger.dissipated_normal, b.ledger.dissipated_normal);
  EXPECT_EQ(a.ledger.dissipated_tangential, b.ledger.dissipated_tangential);
  EXPECT_EQ(a.ledger.dissipated_sliding, b.ledger.dissipated_sliding);
  EXPECT_EQ(a.ledger.dissipated_bottom, b.ledger.dissipated_bottom);
  EXPECT_EQ(a.ledger.work_in, b.ledger.work_in);
}

TEST(Threads, SleepingIndependentOfThreadCount) {
  const ThreadRun a = runScene(1, true, true, DriveMode::Force, 4000);
  const ThreadRun b = runScene(2, true, true, DriveMode::Force, 4000);
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.ledger.dissipated_sleep, b.ledger.dissipated_sleep);
}
