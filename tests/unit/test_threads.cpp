// compute.threads: the step on several cores gives bitwise the serial result
// (forces_slabs.cpp; "The buffered kernel" with sleeping), with
// and without the ledger and friction, with more slabs than row blocks, in
// velocity mode; and the parallel list build gives the serial list.
#include <gtest/gtest.h>

#include <algorithm>
#include <limits>
#include <string>

#include "granular_drag/core/engine.h"

using namespace granular_drag;

namespace {
struct ThreadRun {
  uint64_t hash;
  EnergyLedger ledger;
  size_t contacts;
  int rebuilds;
};
ThreadRun runScene(int threads, bool ledger, bool sleep, DriveMode mode, int steps, double mu = -1) {
  Scene sc;
  if (mu >= 0) sc.contact.mu = mu;
  sc.grains.n = 1500;
  sc.drag_force = 0.05;
  sc.compute.threads = threads;
  sc.sleep.enabled = sleep;
  sc.sleep.time = 2.0;
  Engine e(sc);
  e.enableLedger(ledger);
  if (mode == DriveMode::Velocity) e.command(DriveMode::Velocity, 0.02);
  e.step(steps, true);
  return {e.stateHash(), e.energy(), e.contacts().size(), e.profile().rebuilds};
}
}  // namespace

TEST(Threads, StateHashIndependentOfThreadCount) {
  const ThreadRun a = runScene(1, false, false, DriveMode::Force, 4000);
  for (int t : {2, 3}) {
    const ThreadRun b = runScene(t, false, false, DriveMode::Force, 4000);
    EXPECT_EQ(a.hash, b.hash) << t << " threads";
    EXPECT_EQ(a.contacts, b.contacts);
    EXPECT_EQ(a.rebuilds, b.rebuilds) << t << " threads";  // the parallel rebuild test's answer
    EXPECT_GT(a.rebuilds, 5);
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

// A sleeping bed on two threads shares its steps out only while at least
// 2 Engine::kAwakePerThread grains are awake (engine.cpp): a bed that starts
// awake and falls asleep crosses that bound during the run, and the state
// and the ledger stay the serial ones.
TEST(Threads, SleepingBedCrossesTheParallelBound) {
  auto run = [](int threads, int& awake_early, int& awake_late) {
    Scene sc;
    sc.grains.n = 2 * Engine::kAwakePerThread + 1500;
    sc.drag_force = 0.05;
    sc.compute.threads = threads;
    sc.sleep.enabled = true;
    sc.sleep.start_asleep = false;
    sc.sleep.time = 2.0;
    Engine e(sc);
    e.enableLedger(true);
    const int grains = e.state().mobileEnd() - 1;
    e.step(5);
    awake_early = grains - e.sleepingCount();
    e.step(145, true);
    awake_late = grains - e.sleepingCount();
    return ThreadRun{e.stateHash(), e.energy(), e.contacts().size(), e.profile().rebuilds};
  };
  int e1, l1, e2, l2;
  const ThreadRun a = run(1, e1, l1);
  const ThreadRun b = run(2, e2, l2);
  EXPECT_GE(e2, 2 * Engine::kAwakePerThread);  // the first steps on two threads
  EXPECT_LT(l2, 2 * Engine::kAwakePerThread);  // the last on one
  EXPECT_EQ(e1, e2);
  EXPECT_EQ(l1, l2);
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.contacts, b.contacts);
  EXPECT_EQ(a.ledger.dissipated_sleep, b.ledger.dissipated_sleep);
  EXPECT_EQ(a.ledger.dissipated_normal, b.ledger.dissipated_normal);
}

// 1500 grains are 6 blocks of 256 rows: 4 slabs have boundary rows on every
// edge, 9 leave some slabs empty; mu = 0 runs the frictionless kernels.
TEST(Threads, SlabKernelManySlabsAndFrictionless) {
  const ThreadRun a = runScene(1, true, false, DriveMode::Force, 2000);
  for (int t : {4, 9}) {
    const ThreadRun b = runScene(t, true, false, DriveMode::Force, 2000);
    EXPECT_EQ(a.hash, b.hash) << t << " threads";
    EXPECT_EQ(a.ledger.dissipated_normal, b.ledger.dissipated_normal) << t << " threads";
    EXPECT_EQ(a.ledger.dissipated_sliding, b.ledger.dissipated_sliding) << t << " threads";
  }
  const ThreadRun f1 = runScene(1, true, false, DriveMode::Velocity, 1500, 0.0);
  const ThreadRun f3 = runScene(3, true, false, DriveMode::Velocity, 1500, 0.0);
  EXPECT_EQ(f1.hash, f3.hash);
  EXPECT_EQ(f1.ledger.dissipated_normal, f3.ledger.dissipated_normal);
}

// The team step (step_team.cpp: one parallel region a call, the list
// rebuilt between two regions and the step resumed at its forces) in many
// short calls, as the node steps in lockstep, each ending on a recording
// step: the serial run's bits.  A HealthError raised inside the region
// reaches the caller, names the step, and leaves the engine stopped.
TEST(Threads, TeamStepInShortCallsAndItsErrors) {
  Scene sc;
  sc.grains.n = 1500;
  sc.drag_force = 0.05;
  Scene st = sc;
  st.compute.threads = 2;
  Engine a(sc), b(st);
  a.enableLedger(true);
  b.enableLedger(true);
  constexpr int kSteps = 1200;
  a.step(kSteps, true);
  for (int done = 0, k = 1; done < kSteps; k = k % 13 + 1) {
    const int m = std::min(k, kSteps - done);
    b.step(m, true);
    done += m;
  }
  EXPECT_EQ(a.stateHash(), b.stateHash());
  EXPECT_EQ(a.energy().dissipated_normal, b.energy().dissipated_normal);
  EXPECT_EQ(a.energy().dissipated_bottom, b.energy().dissipated_bottom);
  EXPECT_EQ(a.energy().work_in, b.energy().work_in);
  EXPECT_EQ(a.contacts().size(), b.contacts().size());
  EXPECT_EQ(a.profile().rebuilds, b.profile().rebuilds);
  EXPECT_GT(b.profile().rebuilds, 2);
  b.mutableState().vx[17] = std::numeric_limits<double>::quiet_NaN();
  try {
    b.step(5);
    FAIL() << "no HealthError";
  } catch (const HealthError& err) {
    EXPECT_NE(std::string(err.what()).find("non-finite"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("step 1200"), std::string::npos) << err.what();
  }
  EXPECT_TRUE(b.failed());
  EXPECT_THROW(b.step(1), HealthError);
}

// The parallel build (cells, rows, history merge) gives the serial list and
// history, bit for bit, on a first build and on a rebuild that carries the
// history of a sheared bed.
TEST(Threads, ParallelListBuildIsTheSerialList) {
  Scene sc;
  sc.grains.n = 3000;
  sc.drag_force = 0.05;
  Engine e(sc);
  e.step(600);
  const State& s = e.state();
  size_t carried = 0;
  for (double h : e.neighbors().history) carried += h != 0.0;
  ASSERT_GT(carried, 100u);  // there is history to carry
  for (int t : {2, 3, 5}) {
    NeighborList serial = e.neighbors(), parallel = e.neighbors();
    serial.setThreads(1);
    parallel.setThreads(t);
    serial.update(s, true);
    parallel.update(s, true);
    EXPECT_EQ(serial.start, parallel.start) << t << " threads";
    EXPECT_EQ(serial.nbr, parallel.nbr) << t << " threads";
    EXPECT_EQ(serial.history, parallel.history) << t << " threads";
  }
  NeighborList fresh_serial, fresh_parallel;  // first builds, no history to carry
  fresh_parallel.setThreads(3);
  fresh_serial.configure(e.neighbors().skin(), 1.4, s);
  fresh_parallel.configure(e.neighbors().skin(), 1.4, s);
  fresh_serial.update(s, true);
  fresh_parallel.update(s, true);
  EXPECT_EQ(fresh_serial.start, fresh_parallel.start);
  EXPECT_EQ(fresh_serial.nbr, fresh_parallel.nbr);
}
