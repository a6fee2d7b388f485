// Bottom-plate friction: exact stop, static hold, kinetic acceleration.
#include <gtest/gtest.h>

#include <cmath>

#include "granular_drag/core/bottom.h"
#include "granular_drag/core/engine.h"
#include "test_util.h"

using namespace granular_drag;

namespace {
// One free grain (index 1) away from everything, the other parked.
Engine oneGrain(double g, double mu_b, BottomLaw law = BottomLaw::Static, double v_reg = 1e-3) {
  Scene sc = test::tinyScene(2, g);
  sc.bottom.mu_b = mu_b;
  sc.bottom.law = law;
  sc.bottom.v_reg = v_reg;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 1, -0.25 * s.Ly);
  s.x[1] = 0.0;
  s.y[1] = 0.25 * s.Ly;
  e.rebuildAfterEdit();
  return e;
}
}  // namespace

TEST(Bottom, KickNeverReverses) {
  // no other force (v0 = v*): the dissipation is the kinetic energy removed
  double vx = 1e-6, vy = -2e-6;
  const double lost = bottomFrictionKick(vx, vy, 1.0, 2.0, 1e-6, -2e-6);
  EXPECT_EQ(vx, 0.0);
  EXPECT_EQ(vy, 0.0);
  EXPECT_DOUBLE_EQ(lost, 0.5 * 2.0 * (1e-12 + 4e-12));
  vx = 3.0;
  vy = 4.0;
  const double slid = bottomFrictionKick(vx, vy, 1.0, 1.0, 3.0, 4.0);
  EXPECT_NEAR(std::hypot(vx, vy), 4.0, 1e-15);
  EXPECT_NEAR(vy / vx, 4.0 / 3.0, 1e-15);
  EXPECT_NEAR(slid, 0.5 * (25.0 - 16.0), 1e-14);
}

TEST(Bottom, HeldGrainDissipatesNothing) {
  // A grain at rest kicked by a force below the threshold (v0 = 0, v* = h F/m)
  // is stopped again: nothing moved, so nothing is dissipated (issue 13: the
  // kinetic energy removed from v*, 1/2 m v*^2, was booked every half kick).
  double vx = 0.3, vy = -0.4;
  EXPECT_EQ(bottomFrictionKick(vx, vy, 1.0, 2.0, 0.0, 0.0), 0.0);
  EXPECT_EQ(vx, 0.0);
  EXPECT_EQ(vy, 0.0);
  // The split is exact: 1/2 m (v'^2 - v0^2) = m dv_F.(v0 + v')/2 - dissipation,
  // dv_F = v* - v0 the other forces' share, for a stop and for a slide.
  for (double J : {0.1, 10.0}) {
    const double m = 1.7, v0x = 0.8, v0y = 0.35, sx = 0.9, sy = -0.2;
    double x = sx, y = sy;
    const double d = bottomFrictionKick(x, y, J, m, v0x, v0y);
    const double dk = 0.5 * m * (x * x + y * y - v0x * v0x - v0y * v0y);
    const double wf = 0.5 * m * ((sx - v0x) * (v0x + x) + (sy - v0y) * (v0y + y));
    EXPECT_NEAR(dk, wf - d, 1e-15) << J;
  }
}

TEST(Bottom, SlidingGrainStopsAtV0OverMuG) {
  const double g = 1e-4, mu_b = 0.3, v0 = 0.01;
  Engine e = oneGrain(g, mu_b);
  State& s = e.mutableState();
  s.vx[1] = v0 * 0.6;
  s.vy[1] = v0 * 0.8;
  e.rebuildAfterEdit();
  const double t_stop = v0 / (mu_b * g);
  double t_seen = -1, prev_speed = v0;
  while (e.time() < 2 * t_stop) {
    e.step(1);
    const double sp = std::hypot(s.vx[1], s.vy[1]);
    EXPECT_LE(sp, prev_speed + 1e-18);  // monotone decrease, never reverses
    if (sp > 0) {
      EXPECT_GT(s.vx[1], 0.0);
      EXPECT_GT(s.vy[1], 0.0);
    }
    if (sp == 0 && t_seen < 0) t_seen = e.time();
    prev_speed = sp;
  }
  ASSERT_GT(t_seen, 0);
  EXPECT_NEAR(t_seen, t_stop, e.dt());
  EXPECT_EQ(s.vx[1], 0.0);  // and stays stopped
  EXPECT_EQ(s.vy[1], 0.0);
}

TEST(Bottom, StaticBelowThresholdKineticAbove) {
  const double g = 1e-4, mu_b = 0.3;
  {
    Engine e = oneGrain(g, mu_b);
    const double x0 = e.state().x[1];
    e.setExternalForce(1, 0.99 * mu_b * g, 0.0);  // m = 1
    e.step(5000);
    EXPECT_EQ(e.state().x[1], x0);
    EXPECT_EQ(e.state().vx[1], 0.0);
  }
  {
    Engine e = oneGrain(g, mu_b);
    const double F = 2.5 * mu_b * g;
    e.setExternalForce(1, F, 0.0);
    e.step(1000);
    const double v1 = e.state().vx[1], t1 = e.time();
    e.step(1000);
    const double a = (e.state().vx[1] - v1) / (e.time() - t1);
    EXPECT_NEAR(a / (F - mu_b * g), 1.0, 1e-9);
  }
}

TEST(Bottom, IntruderFeelsNoBottomFriction) {
  Scene sc = test::tinyScene(2, 1e-4);
  sc.drive.mode = DriveMode::Force;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 1, 0.3 * s.Ly);
  s.vx[0] = 0.001;
  e.rebuildAfterEdit();
  e.step(100);
  EXPECT_DOUBLE_EQ(e.state().vx[0], 0.001);
}

TEST(Bottom, PerGrainLawDeceleratesHeavyGrainsLess) {
  // bottom.mass_weighted = false: a force mu_b g on every grain, so a grain
  // of mass m decelerates at mu_b g / m (Eq. 1 as printed in the paper).
  const double g = 1e-4, mu_b = 0.3, v0 = 0.005;
  Scene sc = test::tinyScene(2, g);
  sc.bottom.mu_b = mu_b;
  sc.bottom.mass_weighted = false;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 1, -0.25 * s.Ly);
  s.x[1] = 0.0;
  s.y[1] = 0.25 * s.Ly;
  const double m = 1.96;  // make grain 1 a large one
  s.mass[1] = m;
  s.inv_mass[1] = 1.0 / m;
  s.vx[1] = v0;
  e.rebuildAfterEdit();
  const double t_stop = v0 * m / (mu_b * g);
  while (e.time() < 1.5 * t_stop && s.vx[1] > 0) e.step(1);
  EXPECT_NEAR(e.time(), t_stop, e.dt());
  EXPECT_EQ(s.vx[1], 0.0);
}

// bottom.law = regularised: a grain under a constant sub-threshold force F
// creeps at the closed-form v = v_reg F/(mu_b m g) (the implicit half kick's
// fixed point); above the threshold plus v_reg it slides like the static law.
TEST(Bottom, RegularisedLawCreepsAtVRegTimesForceRatio) {
  const double g = 1e-4, mu_b = 0.3, v_reg = 1e-3;
  for (double ratio : {0.1, 0.5, 0.9}) {
    Engine e = oneGrain(g, mu_b, BottomLaw::Regularised, v_reg);
    e.setExternalForce(1, ratio * mu_b * g, 0.0);
    e.step(20000);
    EXPECT_NEAR(e.state().vx[1], v_reg * ratio, 1e-9 * v_reg) << ratio;
    EXPECT_EQ(e.state().vy[1], 0.0);
  }
  Engine e = oneGrain(g, mu_b, BottomLaw::Regularised, v_reg);
  const double F = 2.5 * mu_b * g;
  e.setExternalForce(1, F, 0.0);
  while (e.state().vx[1] < 2 * v_reg) e.step(100);
  const double v1 = e.state().vx[1], t1 = e.time();
  e.step(1000);
  EXPECT_NEAR((e.state().vx[1] - v1) / (e.time() - t1) / (F - mu_b * g), 1.0, 1e-9);
}

// bottom.law = kinetic: a sliding grain decelerates at mu_b g as with the
// static law, but nothing stops it at zero: afterwards its speed stays
// within one kick's impulse 2 J = mu_b g dt of zero (chatter), and a resting
// grain under any force starts to move.
TEST(Bottom, KineticLawDeceleratesThenChattersAndHoldsNothing) {
  const double g = 1e-4, mu_b = 0.3, v0 = 0.01;
  Engine e = oneGrain(g, mu_b, BottomLaw::Kinetic);
  State& s = e.mutableState();
  s.vx[1] = v0;
  e.rebuildAfterEdit();
  const double t_stop = v0 / (mu_b * g);
  e.step(static_cast<int>(0.5 * t_stop / e.dt()));
  EXPECT_NEAR(s.vx[1], 0.5 * v0, 2 * mu_b * g * e.dt());
  e.step(static_cast<int>(t_stop / e.dt()));
  EXPECT_LE(std::fabs(s.vx[1]), mu_b * g * e.dt() * (1 + 1e-12));
  // Below the threshold the chatter's phase decides: at 0.9 mu_b m g the
  // grain creeps (the static law holds it exactly:
  // StaticBelowThresholdKineticAbove), at exactly half of it the kicks
  // alternate 0, h F/m and the drift sees zero.
  Engine f = oneGrain(g, mu_b, BottomLaw::Kinetic);
  f.setExternalForce(1, 0.9 * mu_b * g, 0.0);
  const double x0 = f.state().x[1];
  f.step(1000);
  EXPECT_GT(f.state().x[1], x0 + 100 * 0.5 * mu_b * g * f.dt() * f.dt());
}

// Every law books the plate's share so that the kick's energy change splits
// exactly (the split of HeldGrainDissipatesNothing).
TEST(Bottom, EveryLawSplitsTheKickEnergyExactly) {
  const double m = 1.7, v0x = 0.8, v0y = 0.35, sx = 0.9, sy = -0.2;
  for (double J : {0.1, 10.0}) {
    for (int law = 0; law < 3; ++law) {
      double x = sx, y = sy, d = 0;
      if (law == 0) d = bottomKick<BottomLaw::Static>(x, y, J, 0.3, m, v0x, v0y);
      if (law == 1) d = bottomKick<BottomLaw::Regularised>(x, y, J, 0.3, m, v0x, v0y);
      if (law == 2) d = bottomKick<BottomLaw::Kinetic>(x, y, J, 0.3, m, v0x, v0y);
      const double dk = 0.5 * m * (x * x + y * y - v0x * v0x - v0y * v0y);
      const double wf = 0.5 * m * ((sx - v0x) * (v0x + x) + (sy - v0y) * (v0y + y));
      EXPECT_NEAR(dk, wf - d, 1e-13 * (1 + std::fabs(dk))) << J << " law " << law;
    }
  }
}

TEST(Bottom, SleepNeedsTheStaticLaw) {
  Scene sc;
  sc.sleep.enabled = true;
  sc.bottom.law = BottomLaw::Regularised;
  try {
    sc.validate();
    FAIL() << "accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("bottom.law = static"), std::string::npos) << e.what();
  }
}
