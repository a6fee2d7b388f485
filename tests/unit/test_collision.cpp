// Two-grain collisions against the closed forms of the linear spring-dashpot
// with no attraction (scene.cpp), and the Coulomb cap on oblique impacts.
#include <gtest/gtest.h>

#include <cmath>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/contact.h"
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

// The contact law itself (contact.h, docs/physics.md "Contact law") on
// hand-computed numbers, with kt != kn and eta_t != eta_n so that a law
// that takes one coefficient for the other fails (every scene above has
// kt = kn and eta_t = eta_n).  Values to 1e-12 relative (round-off).
#define EXPECT_REL(got, want) EXPECT_NEAR(got, want, 1e-12 * std::fabs(want))

// Sticking: F_n = kn delta - eta_n v_n, xi = xi_old + v_t dt,
// F_t = -kt xi - eta_t v_t while |F_t| <= mu F_n.
TEST(ContactLaw, StickingPairIsItsSpringAndDashpot) {
  const ContactParams c{1.0, 0.6, 0.05, 0.03, 0.5};
  const double delta = 0.01, v_n = -0.02, v_t = 0.004, xi_old = 1e-3, dt = 0.05;
  const PairForce f = contactForce<true>(c, delta, v_n, v_t, xi_old, dt);
  EXPECT_REL(f.fn, 0.011);        // 0.01 + 0.05 * 0.02
  EXPECT_REL(f.p_n, 2e-5);        // (kn delta - F_n) v_n = (-0.001)(-0.02)
  EXPECT_FALSE(f.sliding);        // |F_t| = 8.4e-4 < mu F_n = 5.5e-3
  EXPECT_REL(f.xi, 1.2e-3);       // 1e-3 + 0.004 * 0.05
  EXPECT_REL(f.ft, -8.4e-4);      // -0.6 * 1.2e-3 - 0.03 * 0.004
  EXPECT_REL(f.p_tdash, 4.8e-7);  // eta_t v_t^2
}

// Sliding: |F_t| > mu F_n puts F_t on the cone, mu F_n against the trial
// force, and resets the spring onto it, xi = -(F_t + eta_t v_t)/kt, so that
// spring and dashpot give the cone's force again; nothing is booked as
// tangential dashpot.  No attraction: a separating pair whose dashpot would
// pull gets F_n = 0, hence F_t = 0 (the spring reset onto a cone of zero).
TEST(ContactLaw, SlidingPairSitsOnTheConeWithItsSpringReset) {
  const ContactParams c{1.0, 0.6, 0.05, 0.03, 0.2};
  const double delta = 0.01, v_t = 0.02, xi_old = 0.01, dt = 0.05;
  // trial: xi = 0.011, F_t = -0.6 * 0.011 - 0.03 * 0.02 = -7.2e-3; cap 0.2 * 0.01
  const PairForce f = contactForce<true>(c, delta, 0.0, v_t, xi_old, dt);
  EXPECT_REL(f.fn, 0.01);
  EXPECT_TRUE(f.sliding);
  EXPECT_REL(f.ft, -0.002);                        // -mu F_n
  EXPECT_REL(f.xi, (0.002 - 0.03 * 0.02) / 0.6);   // 2.33e-3
  EXPECT_REL(-c.kt * f.xi - c.eta_t * v_t, f.ft);  // the reset spring is on the cone
  EXPECT_EQ(f.p_tdash, 0.0);
  // separating fast: kn delta - eta_n v_n = 0.01 - 0.05 * 0.5 < 0
  const PairForce g = contactForce<true>(c, delta, 0.5, v_t, xi_old, dt);
  EXPECT_EQ(g.fn, 0.0);
  EXPECT_EQ(g.ft, 0.0);
  EXPECT_REL(g.p_n, 0.01 * 0.5);  // the clamp dissipates kn delta v_n
  EXPECT_REL(g.xi, -0.03 * 0.02 / 0.6);
}
#undef EXPECT_REL
