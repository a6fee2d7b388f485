// Whole-engine properties: momentum, energy ledger, periodic wrap,
// determinism, packing, and the drag law's two sides on the paper scene.
#include <gtest/gtest.h>

#include <cmath>
#include <random>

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

TEST(Engine, HistoryCarriedAcrossRebuilds) {
  // A sheared, sticking pair keeps its tangential stretch when the list is
  // rebuilt mid-contact.
  Scene sc = test::tinyScene(2);
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 3, -0.2 * s.Ly);
  s.x[1] = -0.49;
  s.x[2] = 0.49;
  s.y[1] = s.y[2] = 0.25 * s.Ly;
  s.vy[1] = 1e-4;
  e.rebuildAfterEdit();
  e.step(20);
  double h = 0;
  for (size_t k = 0; k < e.neighbors().history.size(); ++k) h += std::fabs(e.neighbors().history[k]);
  ASSERT_GT(h, 0);
  const uint64_t before = e.stateHash();
  // force a rebuild: a copy of the list must carry the same history
  NeighborList nl = e.neighbors();
  nl.update(e.state(), true);
  double h2 = 0;
  for (double x : nl.history) h2 += std::fabs(x);
  EXPECT_DOUBLE_EQ(h, h2);
  EXPECT_EQ(before, e.stateHash());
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
  EXPECT_LT(std::fabs(low.first), 0.5);      // settles within half a grain
  EXPECT_LT(std::fabs(low.second), 1e-5);    // and then does not move
  auto high = run(0.05);
  EXPECT_GT(high.second, 5e-3);              // clearly positive mean speed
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
