// The engine's health guard: NaN, overlap and energy-balance violations stop
// the run with a message saying what, when and which particles.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/engine.h"
#include "test_util.h"

using namespace granular_drag;

TEST(Health, NonFiniteVelocityStopsAndNamesTheParticle) {
  Scene sc;
  sc.grains.n = 300;
  sc.intruder.diameter = 4;
  Engine e(sc);
  e.step(10);
  e.mutableState().vx[17] = std::numeric_limits<double>::quiet_NaN();
  try {
    e.step(5);
    FAIL() << "no HealthError";
  } catch (const HealthError& err) {
    EXPECT_NE(std::string(err.what()).find("non-finite"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("17"), std::string::npos) << err.what();
    EXPECT_NE(std::string(err.what()).find("step 10"), std::string::npos) << err.what();
    ASSERT_FALSE(err.particles.empty());
    EXPECT_EQ(err.particles[0], 17);
  }
  EXPECT_TRUE(e.failed());
  EXPECT_THROW(e.step(1), HealthError);  // stays stopped
  e.reset(3);                            // a reset clears it
  EXPECT_FALSE(e.failed());
  e.step(10);
  EXPECT_TRUE(std::isfinite(e.state().vx[17]));
}

TEST(Health, OverlapAboveBoundStopsAndNamesThePair) {
  Scene sc;
  sc.health.max_overlap = 0.05;
  EXPECT_THROW(
      {
        try {
          simulateBinaryCollision(sc, 1.0, 1.0, 1.0, 0.0);  // fast head-on: overlap ~0.7 d
        } catch (const HealthError& err) {
          EXPECT_NE(std::string(err.what()).find("health.max_overlap"), std::string::npos) << err.what();
          EXPECT_EQ(err.particles.size(), 2u);
          throw;
        }
      },
      HealthError);
  // the same impact at a gentle speed passes
  EXPECT_NO_THROW(simulateBinaryCollision(sc, 1.0, 1.0, 0.02, 0.0));
}

TEST(Health, EnergyFromNowhereStops) {
  // Energy that appears outside the ledger (here: a grain kicked by hand,
  // as a blow-up would) trips the energy check at the default bound.
  Scene sc;
  sc.drag_force = 0.05;
  sc.health.check_interval = 200;
  Engine e(sc);
  e.enableLedger(true);
  e.step(1000);
  // spin a grain up by hand: 0.5 I w^2 = 0.56 kn d^2 from nowhere (a spin,
  // so no overlap grows large enough to trip the overlap check first)
  e.mutableState().w[42] += 3.0 / e.state().radius[42];
  try {
    e.step(1000);
    FAIL() << "no HealthError";
  } catch (const HealthError& err) {
    EXPECT_NE(std::string(err.what()).find("energy residual"), std::string::npos) << err.what();
    EXPECT_EQ(err.step % 200, 0u);
  }
  // the same runs without the kick pass, also at drag_force = 0 (nothing put
  // in: round-off must not read as a blow-up) and with a final check
  for (double F : {0.05, 0.0}) {
    Scene ok;
    ok.drag_force = F;
    ok.health.check_interval = 200;
    Engine f(ok);
    f.enableLedger(true);
    EXPECT_NO_THROW(f.step(3000)) << F;
    EXPECT_NO_THROW(f.checkHealthNow()) << F;
  }
}
