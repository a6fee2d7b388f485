// Whole-engine properties: momentum, energy ledger, periodic wrap,
// determinism, packing, and the drag law's two sides on the paper scene.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <random>
#include <string>
#include <tuple>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/packing.h"
#include "test_util.h"

using namespace granular_drag;

TEST(Engine, MomentumConservedWithoutBottomFrictionAndDrive) {
  Scene sc;
  sc.grains.n = 400;
  sc.phi = 0.5;
  sc.bottom.g = 0.0;
  sc.drag_force = 0.0;
  Engine e(sc);
  State& s = e.mutableState();
  // walls out of reach, random velocities
  for (int i = s.mobileEnd(); i < s.size(); ++i) s.y[i] *= 100.0;
  std::mt19937 rng(3);
  std::normal_distribution<double> nd(0.0, 0.01);
  for (int i = 0; i < s.mobileEnd(); ++i) {
    s.vx[i] = nd(rng);
    s.vy[i] = nd(rng);
    s.w[i] = nd(rng);
  }
  e.rebuildAfterEdit();
  auto P = [&] {
    double px = 0, py = 0;
    for (int i = 0; i < s.mobileEnd(); ++i) {
      px += s.mass[i] * s.vx[i];
      py += s.mass[i] * s.vy[i];
    }
    return std::make_pair(px, py);
  };
  double scale = 0;
  for (int i = 0; i < s.mobileEnd(); ++i) scale += s.mass[i] * std::hypot(s.vx[i], s.vy[i]);
  auto p0 = P();
  e.step(3000);
  auto p1 = P();
  ASSERT_GT(e.maxOverlapSeen(), 0.0);  // there were collisions
  EXPECT_LT(std::fabs(p1.first - p0.first) / scale, 1e-12);
  EXPECT_LT(std::fabs(p1.second - p0.second) / scale, 1e-12);
}

namespace {
double ledgerResidual(double dt_fraction, double T) {
  Scene sc;  // phi = 0.80 paper scene
  sc.dt_fraction = dt_fraction;
  sc.drag_force = 0.05;
  Engine e(sc);
  e.enableLedger(true);
  e.step(static_cast<int>(std::lround(T / e.dt())));
  EnergyLedger L = e.energy();
  EXPECT_GT(L.work_in, 0.0);
  EXPECT_GT(L.dissipated_bottom, 0.0);
  EXPECT_GT(L.dissipated_normal, 0.0);
  EXPECT_GT(L.dissipated_sliding + L.dissipated_tangential, 0.0);
  return std::fabs(L.relativeResidual());
}
}  // namespace

TEST(Engine, EnergyLedgerBalancesAndConverges) {
  const double r1 = ledgerResidual(0.02, 300.0);
  const double r2 = ledgerResidual(0.01, 300.0);
  EXPECT_LT(r1, 1e-3);
  // the residual shrinks when dt is halved (order >= 1; see docs)
  EXPECT_LT(r2, 0.6 * r1) << r1 << " " << r2;
}

TEST(Engine, PeriodicWrapGivesIdenticalForces) {
  Scene sc = test::tinyScene(2);
  sc.contact.mu = 0.3;
  auto force = [&](double xc) {
    Engine e(sc);
    State& s = e.mutableState();
    test::parkGrains(s, 3, -0.2 * s.Ly);
    const double L = s.Lx;
    auto wrap = [L](double x) { return x - L * std::floor((x + 0.5 * L) / L); };
    s.x[1] = wrap(xc - 0.495);
    s.x[2] = wrap(xc + 0.495);
    s.y[1] = 0.25 * s.Ly;
    s.y[2] = 0.25 * s.Ly + 0.05;
    s.vx[1] = 0.01;
    s.vy[1] = 0.003;
    s.w[2] = 0.02;
    e.rebuildAfterEdit();
    e.step(3);
    return std::array<double, 3>{e.state().fx[1], e.state().fy[1], e.state().tq[1]};
  };
  Scene probe = sc;
  probe.derive();
  const double L = probe.derived.Lx;
  auto interior = force(0.3);
  auto straddle = force(0.5 * L);  // pair straddles x = +-Lx/2
  ASSERT_GT(std::fabs(interior[0]), 1e-6);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(interior[k], straddle[k], 1e-12 * (1 + std::fabs(interior[k])));
}

TEST(Engine, SameSeedSameStateHash) {
  Scene sc;
  sc.drag_force = 0.05;
  Engine a(sc), b(sc);
  a.step(10000);
  b.step(5000);
  b.step(5000);
  EXPECT_EQ(a.stateHash(), b.stateHash());
  Scene sc2 = sc;
  sc2.seed = 2;
  Engine c(sc2);
  c.step(10);
  EXPECT_NE(a.stateHash(), c.stateHash());
}

TEST(Packing, MeetsPhiAndOverlapBounds) {
  for (double phi : {0.75, 0.80}) {
    for (uint64_t seed : {1, 7}) {
      Scene sc;
      sc.phi = phi;
      sc.seed = seed;
      Engine e(sc);
      EXPECT_NEAR(e.achievedPhi(), phi, 1e-4);
      EXPECT_LT(e.currentMaxOverlap(), 1e-3);
      // every grain between the walls, none inside the intruder
      const State& s = e.state();
      for (int i = 1; i < s.mobileEnd(); ++i) {
        EXPECT_LT(std::fabs(s.y[i]), 0.5 * s.Ly);
        EXPECT_GT(std::hypot(s.x[i] - s.x[0], s.y[i] - s.y[0]), s.radius[0] + s.radius[i] - 1e-3);
      }
    }
  }
}

// The packing's progress hook (the headless tool's SIGINT check) is reached
// in every phase, inside the neighbour builds too, and cancels in each; the
// packing is bitwise the same with and without it.  20000 grains: more than
// one chunk of the chunked loops and NeighborList::kPollRows rows.
TEST(Packing, ProgressHookReachesEveryPhaseAndChangesNothing) {
  Scene sc;
  sc.grains.n = 20000;
  const Engine plain(sc);
  std::map<std::string, int> calls;
  Scene hooked = sc;
  hooked.packing.progress = [&](const PackingProgress& p) {
    ++calls[p.phase];
    return true;
  };
  const Engine e(hooked);
  EXPECT_GE(calls["placement"], 2);
  EXPECT_GE(calls["relaxation"], 10);
  EXPECT_GE(calls["setup"], 2);  // the engine's first list of the packed bed
  EXPECT_EQ(calls.size(), 3u);
  EXPECT_EQ(e.stateHash(), plain.stateHash());
  EXPECT_EQ(e.state().x, plain.state().x);
  EXPECT_EQ(e.state().y, plain.state().y);
  EXPECT_EQ(e.state().radius, plain.state().radius);
  for (const char* phase : {"placement", "relaxation", "setup"}) {
    Scene stop = sc;
    stop.packing.progress = [phase](const PackingProgress& p) { return std::string(p.phase) != phase; };
    EXPECT_THROW(Engine{stop}, PackingCancelled) << phase;
  }
}

TEST(NeighborList, HistoryCarriedToTheSamePairAcrossRebuilds) {
  // Every listed pair gets its own history value; the grains move so that
  // the rebuilt list gains and loses pairs (its rows shift); each pair kept
  // must carry exactly its own value, each new pair must start at 0.  A
  // merge that drops, swaps or shifts histories fails here.
  Scene sc;
  sc.grains.n = 600;
  Engine e(sc);
  State s = e.state();
  NeighborList nl = e.neighbors();
  auto value = [](int i, int j) { return 1.0 + i + 1e-4 * j; };
  for (int i = 0; i + 1 < static_cast<int>(nl.start.size()); ++i)
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) nl.history[k] = value(i, nl.nbr[k]);
  auto listed = [](const NeighborList& l, int i, int j) {
    for (int k = l.start[i]; k < l.start[i + 1]; ++k)
      if (l.nbr[k] == j) return true;
    return false;
  };
  const NeighborList before = nl;
  // move every grain by up to 0.4 d (beyond the skin): pairs come and go
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-0.4, 0.4);
  for (int i = 1; i < s.mobileEnd(); ++i) {
    s.x[i] += u(rng);
    s.y[i] = std::max(-0.45 * s.Ly, std::min(0.45 * s.Ly, s.y[i] + u(rng)));
    if (s.x[i] >= 0.5 * s.Lx) s.x[i] -= s.Lx;
    if (s.x[i] < -0.5 * s.Lx) s.x[i] += s.Lx;
  }
  ASSERT_TRUE(nl.update(s, true));
  int kept = 0, fresh = 0, lost = 0;
  for (int i = 0; i + 1 < static_cast<int>(nl.start.size()); ++i)
    for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
      const int j = nl.nbr[k];
      if (listed(before, i, j)) {
        ++kept;
        ASSERT_EQ(nl.history[k], value(i, j)) << "pair (" << i << ", " << j << ")";
      } else {
        ++fresh;
        ASSERT_EQ(nl.history[k], 0.0) << "new pair (" << i << ", " << j << ")";
      }
    }
  for (int i = 0; i + 1 < static_cast<int>(before.start.size()); ++i)
    for (int k = before.start[i]; k < before.start[i + 1]; ++k) lost += !listed(nl, i, before.nbr[k]);
  EXPECT_GT(kept, 500);  // the test exercised every case
  EXPECT_GT(fresh, 50);
  EXPECT_GT(lost, 50);
}

TEST(Engine, ListRebuildsDoNotChangeTheRun) {
  // A sheared, driven bed run with a skin that rebuilds the list every few
  // steps gives bitwise the run with the default skin: forces depend only
  // on the pairs in contact, and their tangential springs must survive
  // every rebuild mid-contact.
  auto run = [](double skin) {
    Scene sc;
    sc.grains.n = 800;
    sc.drag_force = 0.05;
    sc.neighbor.skin = skin;
    Engine e(sc);
    e.step(3000);
    double h = 0;
    for (double x : e.neighbors().history) h += std::fabs(x);
    return std::make_tuple(e.stateHash(), e.profile().rebuilds, h);
  };
  const auto [ha, ra, sa] = run(0.3);
  const auto [hb, rb, sb] = run(0.02);
  ASSERT_GT(sa, 0.0);     // sticking contacts carried history
  ASSERT_GT(rb, 5 * ra);  // the small skin rebuilt far more often
  EXPECT_EQ(ha, hb);
  EXPECT_EQ(sa, sb);
}

TEST(DragLaw, StuckBelowYieldMovesAbove) {
  auto run = [](double F) {
    Scene sc;  // phi = 0.80
    sc.drag_force = F;
    Engine e(sc);
    const double x0 = e.intruder().x;
    e.step(static_cast<int>(std::lround(1000.0 / e.dt())));
    const double x1 = e.intruder().x, t1 = e.time();
    e.step(static_cast<int>(std::lround(500.0 / e.dt())));
    return std::make_pair(x1 - x0, (e.intruder().x - x1) / (e.time() - t1));
  };
  auto low = run(0.005);
  EXPECT_LT(std::fabs(low.first), 0.5);    // settles within half a grain
  EXPECT_LT(std::fabs(low.second), 1e-5);  // and then does not move
  auto high = run(0.05);
  EXPECT_GT(high.second, 5e-3);  // clearly positive mean speed
}

// The intruder's rotation angle (intruder/pose orientation) is its spin
// summed over the steps; a reset starts it again at 0.
TEST(Engine, IntruderAngleIsTheSpinIntegrated) {
  Scene sc;
  sc.grains.n = 200;
  sc.drag_force = 0.05;
  Engine e(sc);
  double angle = 0;
  for (int k = 0; k < 400; ++k) {
    e.step(1);
    angle += e.dt() * e.intruder().w;
  }
  EXPECT_NEAR(e.intruder().angle, angle, 1e-12 * (1 + std::fabs(angle)));
  e.reset(3);
  EXPECT_EQ(e.intruder().angle, 0.0);
}

// A reset packs aside: cancelled by the packing's hook (a node shutting
// down) or failing, it leaves the running bed exactly as it was.
TEST(Engine, ACancelledResetLeavesTheBedAsItWas) {
  auto stop = std::make_shared<bool>(false);
  const Scene sc = test::cancellableBed(stop, 0.05);
  Engine e(sc);
  e.step(50);
  const uint64_t before = e.stateHash();
  const double t = e.time();
  *stop = true;
  EXPECT_THROW(e.reset(3), PackingCancelled);
  EXPECT_EQ(e.stateHash(), before);
  EXPECT_EQ(e.time(), t);
  // and it runs on as the same bed would have
  Scene plain = sc;
  plain.packing.progress = nullptr;
  Engine ref(plain);
  ref.step(50);
  ASSERT_EQ(ref.stateHash(), before);
  e.step(30);
  ref.step(30);
  EXPECT_EQ(e.stateHash(), ref.stateHash());
  *stop = false;
  e.reset(3);  // a reset that completes still gives seed 3's bed
  ref.reset(3);
  EXPECT_EQ(e.stateHash(), ref.stateHash());
}

// The rebuild test (neighbors.h): the list is rebuilt as soon as any mobile
// particle, the intruder and the last grain included, has moved more than
// skin/2 since the build (two particles closing in from both sides can then
// have eaten up the skin), and not before; in the serial (blocked) scan and
// the threaded one.
TEST(NeighborList, EveryParticleCountsInTheRebuildTest) {
  Scene sc;
  sc.grains.n = 500;
  Engine e(sc);
  const State& s0 = e.state();
  const double half = 0.5 * e.neighbors().skin();
  for (int threads : {1, 2}) {
    for (int i : {0, 1, s0.mobileEnd() / 2, s0.mobileEnd() - 1}) {
      NeighborList l = e.neighbors();
      l.setThreads(threads);
      State s = s0;
      s.y[i] += 0.98 * half;
      EXPECT_FALSE(l.update(s)) << "particle " << i << ", threads " << threads;
      s.y[i] = s0.y[i] + 1.02 * half;
      EXPECT_TRUE(l.update(s)) << "particle " << i << ", threads " << threads;
    }
  }
}

// Disks: I = m a^2 / 2 for every grain and the intruder (docs/physics.md:
// the torques -a F_t act on the disks' spin); walls are fixed (no inverse
// mass or inertia).
TEST(Packing, DisksHaveInertiaHalfMASquared) {
  Scene sc;
  sc.grains.n = 200;
  Engine e(sc);
  const State& s = e.state();
  EXPECT_DOUBLE_EQ(s.mass[0], sc.intruder.diameter * sc.intruder.diameter);
  for (int i = 0; i < s.mobileEnd(); ++i) {
    const double a = s.radius[i], m = s.mass[i];
    EXPECT_NEAR(s.inv_mass[i] * m, 1.0, 1e-15) << i;
    EXPECT_NEAR(s.inv_inertia[i] * 0.5 * m * a * a, 1.0, 1e-15) << i;
  }
  for (int i = s.mobileEnd(); i < s.size(); ++i) {
    EXPECT_EQ(s.inv_mass[i], 0.0) << i;
    EXPECT_EQ(s.inv_inertia[i], 0.0) << i;
  }
}
