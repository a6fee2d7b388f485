// The serial force phase's two forms (forces_vector.cpp): the vectorised
// law pass + ordered sum pass must give the scalar loop's state and ledger
// bit for bit, with and without friction and the ledger, in both drive
// modes, across list rebuilds, and on a bed that flows (pairs entering and
// leaving contact every step), and the contact records of a recording step.
#include <gtest/gtest.h>

#include "granular_drag/core/engine.h"

using namespace granular_drag;

namespace {
struct KernelRun {
  uint64_t hash;
  EnergyLedger ledger;
  int rebuilds;
  double max_overlap;
};

KernelRun run(bool vector, double mu, bool ledger, DriveMode mode, int steps) {
  Scene sc;
  sc.grains.n = 800;
  sc.drag_force = 0.08;
  sc.contact.mu = mu;
  Engine e(sc);
  e.useKernel(vector ? Engine::Kernel::Vector : Engine::Kernel::Scalar);
  e.enableLedger(ledger);
  if (mode == DriveMode::Velocity) e.command(DriveMode::Velocity, 0.02);
  e.step(steps);
  return {e.stateHash(), e.energy(), e.neighbors().rebuilds(), e.maxOverlapSeen()};
}

void expectSame(const KernelRun& a, const KernelRun& b) {
  EXPECT_EQ(a.hash, b.hash);
  EXPECT_EQ(a.rebuilds, b.rebuilds);
  EXPECT_EQ(a.max_overlap, b.max_overlap);
  EXPECT_EQ(a.ledger.dissipated_normal, b.ledger.dissipated_normal);
  EXPECT_EQ(a.ledger.dissipated_tangential, b.ledger.dissipated_tangential);
  EXPECT_EQ(a.ledger.dissipated_sliding, b.ledger.dissipated_sliding);
  EXPECT_EQ(a.ledger.dissipated_bottom, b.ledger.dissipated_bottom);
  EXPECT_EQ(a.ledger.work_in, b.ledger.work_in);
}
}  // namespace

TEST(Kernels, VectorMatchesSerialBitwise) {
  for (bool ledger : {false, true}) {
    const KernelRun a = run(false, 0.3, ledger, DriveMode::Force, 3000);
    const KernelRun b = run(true, 0.3, ledger, DriveMode::Force, 3000);
    SCOPED_TRACE(ledger ? "ledger on" : "ledger off");
    EXPECT_GT(a.rebuilds, 2);  // the list was rebuilt: owners recomputed
    expectSame(a, b);
  }
}

TEST(Kernels, VectorMatchesSerialFrictionlessAndHeld) {
  expectSame(run(false, 0.0, true, DriveMode::Force, 2000), run(true, 0.0, true, DriveMode::Force, 2000));
  expectSame(run(false, 0.3, true, DriveMode::Velocity, 2000),
             run(true, 0.3, true, DriveMode::Velocity, 2000));
}

TEST(Kernels, TheRunsDiffer) {
  // the comparison above can fail: another force gives another state
  const KernelRun a = run(true, 0.3, false, DriveMode::Force, 500);
  const KernelRun b = run(true, 0.25, false, DriveMode::Force, 500);
  EXPECT_NE(a.hash, b.hash);
}

TEST(Kernels, VectorRecordsTheSerialContacts) {
  // the stress observables' input: the same records, in the same order
  auto records = [](bool vector) {
    Scene sc;
    sc.grains.n = 800;
    sc.drag_force = 0.08;
    Engine e(sc);
    e.useKernel(vector ? Engine::Kernel::Vector : Engine::Kernel::Scalar);
    e.enableLedger(true);
    e.step(700, true);
    return std::make_pair(e.stateHash(), e.contacts());
  };
  const auto a = records(false), b = records(true);
  EXPECT_EQ(a.first, b.first);
  ASSERT_EQ(a.second.size(), b.second.size());
  ASSERT_GT(a.second.size(), 500u);
  for (size_t k = 0; k < a.second.size(); ++k) {
    const ContactRecord &p = a.second[k], &q = b.second[k];
    ASSERT_EQ(p.i, q.i) << k;
    ASSERT_EQ(p.j, q.j) << k;
    EXPECT_EQ(p.fx, q.fx) << k;
    EXPECT_EQ(p.fy, q.fy) << k;
    EXPECT_EQ(p.rx, q.rx) << k;
    EXPECT_EQ(p.ry, q.ry) << k;
    EXPECT_EQ(p.cx, q.cx) << k;
    EXPECT_EQ(p.cy, q.cy) << k;
  }
}

TEST(Kernels, EveryKernelRecordsInRowOrderWithTheIntruderFirst) {
  // SurfaceStressAccumulator stops at the first record past the intruder's
  // row: the records' owners ascend, whichever kernel took them
  struct Case {
    const char* name;
    Engine::Kernel kernel;
    int threads;
    bool sleep;
  };
  for (const Case& k :
       {Case{"scalar", Engine::Kernel::Scalar, 1, false}, Case{"vector", Engine::Kernel::Vector, 1, false},
        Case{"slabs", Engine::Kernel::Auto, 2, false}, Case{"sleeping", Engine::Kernel::Auto, 1, true}}) {
    Scene sc;
    sc.grains.n = 800;
    sc.drag_force = 0.08;
    sc.compute.threads = k.threads;
    sc.sleep.enabled = k.sleep;
    sc.sleep.time = 2.0;
    Engine e(sc);
    e.useKernel(k.kernel);
    e.step(700, true);
    const std::vector<ContactRecord>& r = e.contacts();
    ASSERT_GT(r.size(), 300u) << k.name;
    ASSERT_EQ(r.front().i, 0) << k.name << ": the intruder touches grains after 700 steps at F = 0.08";
    for (size_t c = 1; c < r.size(); ++c) ASSERT_LE(r[c - 1].i, r[c].i) << k.name << " record " << c;
  }
}
