// Two-grain collisions against the closed forms of the linear spring-dashpot
// with no attraction (scene.cpp), and the Coulomb cap on oblique impacts.
#include <gtest/gtest.h>

#include <cmath>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/engine.h"
#include "test_util.h"

using namespace granular_drag;

namespace {

// Error of e_n and t_contact averaged over impact phases (the step at which
// contact begins, varied through the impact speed): the dashpot switches on
// discontinuously, so one collision's error has a phase-dependent part of
// O(dt) that averages out, leaving the integrator's O(dt^2).
struct Errors {
  double e, t;
};
Errors phaseAveragedError(double dt_fraction, double d1, double d2) {
  Scene sc;
  sc.dt_fraction = dt_fraction;
  const double m1 = d1 * d1, m2 = d2 * d2, meff = m1 * m2 / (m1 + m2);
  sc.derive();
  const double e_ref = restitution(sc.contact.kn, sc.derived.eta_n, meff);
  const double t_ref = contactDuration(sc.contact.kn, sc.derived.eta_n, meff);
  double se = 0, st = 0;
  const int K = 200;
  for (int k = 0; k < K; ++k) {
    auto c = simulateBinaryCollision(sc, d1, d2, 0.01 * (1.0 + 1.0 * k / K), 0.0);
    se += c.e_n;
    st += c.t_contact;
  }
  return {std::fabs(se / K / e_ref - 1), std::fabs(st / K / t_ref - 1)};
}

}  // namespace

TEST(Collision, HeadOnMatchesClosedFormsAtDefaultStep) {
  Scene sc;  // default e_n = 0.8 for small-small, dt = t_c/25
  sc.derive();
  for (auto sizes : {std::pair<double, double>{1.0, 1.0}, {1.0, 1.4}, {1.4, 1.4}, {1.0, 10.0}}) {
    const double m1 = sizes.first * sizes.first, m2 = sizes.second * sizes.second;
    const double meff = m1 * m2 / (m1 + m2);
    auto c = simulateBinaryCollision(sc, sizes.first, sizes.second, 0.02, 0.0);
    const double e_ref = restitution(sc.contact.kn, sc.derived.eta_n, meff);
    const double t_ref = contactDuration(sc.contact.kn, sc.derived.eta_n, meff);
    EXPECT_NEAR(c.e_n / e_ref, 1.0, 1e-2) << sizes.first << "-" << sizes.second;
    EXPECT_NEAR(c.t_contact / t_ref, 1.0, 1e-2) << sizes.first << "-" << sizes.second;
    EXPECT_LT(c.momentum_error, 1e-12);
  }
  // the small-small pair's restitution is the scene's e_n
  auto c = simulateBinaryCollision(sc, 1.0, 1.0, 0.02, 0.0);
  EXPECT_NEAR(c.e_n, 0.8, 8e-3);
}

TEST(Collision, ErrorShrinksAtSecondOrder) {
  // measured (docs/STABILITY.md): e_n error 6.2e-3, 1.4e-3, 4.2e-4 and
  // t_contact error 2.5e-3, 5.9e-4, 1.4e-4 at t_c/12.5, t_c/25, t_c/50
  Errors a = phaseAveragedError(0.08, 1.0, 1.0);
  Errors b = phaseAveragedError(0.04, 1.0, 1.0);
  Errors c = phaseAveragedError(0.02, 1.0, 1.0);
  // second order: each halving divides the error by ~4; demand > 2.8
  EXPECT_GT(a.t / b.t, 3.5) << a.t << " " << b.t;
  EXPECT_GT(b.t / c.t, 3.5) << b.t << " " << c.t;
  EXPECT_GT(a.e / b.e, 2.8) << a.e << " " << b.e;
  EXPECT_GT(b.e / c.e, 2.8) << b.e << " " << c.e;
  EXPECT_LT(c.e, 1e-3);
}

TEST(Collision, LinearClosedFormDiffersFromNoAttraction) {
  // The clamp makes grains leave a little faster than exp(-gamma t_c).
  Scene sc;
  sc.derive();
  EXPECT_GT(restitution(1.0, sc.derived.eta_n, 0.5), restitutionLinear(1.0, sc.derived.eta_n, 0.5));
  EXPECT_NEAR(etaFromRestitution(1.0, restitution(1.0, 0.3, 0.7), 0.7), 0.3, 1e-10);
  EXPECT_EQ(etaFromRestitution(1.0, 1.0, 0.5), 0.0);
}

TEST(Collision, ObliqueImpactObeysCoulombCap) {
  // A grazing impact (70 degrees between velocity and line of centres)
  // slides: at every step of the contact the tangential force is at most
  // mu |F_n|, and the tangential impulse at most mu times the normal one.
  Scene sc = test::tinyScene(2);
  sc.contact.mu = 0.3;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 3, -0.2 * s.Ly);
  const double ang = 70.0 * M_PI / 180.0, v = 0.02;
  s.x[2] = 0.0;
  s.y[2] = 0.25 * s.Ly;
  s.x[1] = -(std::cos(ang) + 0.05);
  s.y[1] = s.y[2] - std::sin(ang);
  s.vx[1] = v;
  e.rebuildAfterEdit();
  double Jn = 0, Jt = 0;
  int contact_steps = 0, sliding_steps = 0;
  for (int k = 0; k < 20000; ++k) {
    e.step(1, true);
    for (const auto& c : e.contacts()) {
      if (c.i != 1 || c.j != 2) continue;
      const double r = std::hypot(c.rx, c.ry), nx = c.rx / r, ny = c.ry / r;
      const double fn = c.fx * nx + c.fy * ny, ft = -c.fx * ny + c.fy * nx;
      EXPECT_LE(std::fabs(ft), sc.contact.mu * fn * (1 + 1e-12) + 1e-15);
      if (std::fabs(ft) >= sc.contact.mu * fn * (1 - 1e-9)) ++sliding_steps;
      Jn += fn * e.dt();
      Jt += std::fabs(ft) * e.dt();
      ++contact_steps;
    }
    if (contact_steps > 0 && e.contacts().empty()) break;
  }
  ASSERT_GT(contact_steps, 20);
  EXPECT_GT(sliding_steps, 0);  // a grazing impact must slide
  EXPECT_LE(Jt, sc.contact.mu * Jn * (1 + 1e-9));
}

TEST(Collision, ObliqueImpactLosesEnergyAndConservesMomentum) {
  // With kt = kn the tangential spring of a disk pair oscillates sqrt(3)
  // times faster than the normal one (rotational inertia), so a sticking
  // impact can leave with the slip reversed or not: e_t has no closed form
  // here and is measured (collision.h).  It must lie in [-1, 1] and the
  // collision must conserve momentum.
  Scene sc;
  sc.derive();
  for (double ang : {0.1, 0.4, 0.8, 1.2}) {
    auto c = simulateBinaryCollision(sc, 1.0, 1.0, 0.02, ang);
    EXPECT_GE(c.e_t, -1.0) << ang;
    EXPECT_LE(c.e_t, 1.0) << ang;
    EXPECT_GT(c.e_n, 0.7) << ang;
    EXPECT_LT(c.e_n, 0.9) << ang;
    EXPECT_LT(c.momentum_error, 1e-12) << ang;
  }
}

TEST(Collision, LeavesTheBaseScenesPackingHookAlone) {
  // The tool's summary runs these experiments on the engine's scene, whose
  // packing hook was made for the bed's own packing (and captured what lived
  // then): the experiments' two-particle packings must not call it.
  Scene sc;
  int calls = 0;
  sc.packing.progress = [&calls](const PackingProgress&) {
    ++calls;
    return false;  // a call would also cancel the experiment's packing
  };
  const BinaryCollision c = simulateBinaryCollision(sc, 1.0, 1.0, 0.01, 0.3);
  EXPECT_GT(c.e_n, 0.0);
  EXPECT_GT(meanTangentialRestitution(sc, 1.0, 4.0, 2), -1.0);
  EXPECT_EQ(calls, 0);
}
