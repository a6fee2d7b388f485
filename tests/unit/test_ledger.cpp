// The energy ledger closes (issue 13, item 6): in a jammed bed, where grains
// are held at rest by static bottom friction against contact forces, the
// residual stays a small fraction of the work and does not grow with time.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>

#include "granular_drag/core/engine.h"
#include "granular_drag/io/scene_file.h"
#include "test_util.h"

using namespace granular_drag;

// One grain on the plate pushed by a constant force below mu_b m g: it must
// stay exactly at rest, and the ledger must book nothing.  Before the fix the
// plate booked 1/2 m (h F/m)^2 per half kick (dt^2 F^2 / (4 m) per step) for
// a grain that never moved, and the residual grew linearly with the steps.
TEST(Ledger, HeldGrainBooksNothing) {
  Scene sc = test::tinyScene(2, 1e-4);
  sc.bottom.mu_b = 0.3;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 1, -0.25 * s.Ly);
  s.x[1] = 0.0;
  s.y[1] = 0.25 * s.Ly;
  e.rebuildAfterEdit();
  e.setExternalForce(1, 0.8 * 0.3 * 1e-4 * s.mass[1], 0.0);  // 0.8 of what the plate holds
  e.enableLedger(true);
  const double x0 = s.x[1];
  e.step(20000);
  EXPECT_EQ(e.state().x[1], x0);
  EXPECT_EQ(e.state().vx[1], 0.0);
  const EnergyLedger L = e.energy();
  EXPECT_EQ(L.work_in, 0.0);
  EXPECT_EQ(L.dissipated_bottom, 0.0);  // old code: 5.7e-9 (20000 dt^2 F^2 / (4 m))
  EXPECT_EQ(L.residual(), 0.0);
}

namespace {
// The reference scene (config/reference_phi080.yaml: exact static bottom
// friction) at a drag force below yield: the intruder moves a fraction of a grain, then the
// bed is jammed and nothing more is put in.
Engine jammedBed() {
  SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/reference_phi080.yaml");
  sf.scene.drag_force = 0.005;
  return Engine(sf.scene);
}
}  // namespace

TEST(Ledger, JammedBedClosesAndDoesNotGrow) {
  Engine e = jammedBed();
  e.enableLedger(true);
  const int half = static_cast<int>(std::lround(500.0 / e.dt()));
  e.step(half);
  const EnergyLedger a = e.energy();
  e.step(half);
  const EnergyLedger b = e.energy();
  ASSERT_GT(b.work_in, 0.0);
  ASSERT_GT(b.dissipated_bottom, 0.0);
  // Below 1e-3 of the work at 1000 t0 (old code: 0.042, growing linearly:
  // 0.020 at 500 t0).  Measured after the fix: 4.8e-6.
  EXPECT_LT(std::fabs(b.residual()) / b.work_in, 1e-3) << b.residual() << " " << b.work_in;
  // Not growing: between 500 and 1000 t0 the residual changes by less than
  // 1e-5 of the work (old code: +0.022 of the work; after the fix: ~1e-8).
  EXPECT_LT(std::fabs(b.residual() - a.residual()) / b.work_in, 1e-5)
      << a.residual() << " -> " << b.residual() << " (work " << b.work_in << ")";
}

// The same with sleeping on (sleep.cpp): sleepers are not kicked, and the
// kinetic energy zeroed on falling asleep is booked as dissipated_sleep.
TEST(Ledger, JammedBedClosesWithSleeping) {
  SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/reference_phi080.yaml");
  sf.scene.drag_force = 0.005;
  sf.scene.sleep.enabled = true;
  Engine e(sf.scene);
  e.enableLedger(true);
  e.step(static_cast<int>(std::lround(1000.0 / e.dt())));
  const EnergyLedger L = e.energy();
  ASSERT_GT(L.work_in, 0.0);
  EXPECT_LT(std::fabs(L.residual()) / L.work_in, 1e-4) << L.residual() << " " << L.work_in;
}

// The plate's other readings (bottom.law, core/bottom.h) book their share
// of the ledger the same way: on the paper scene (per grain) with the
// regularised and the kinetic law, a moving intruder's ledger closes.  Measured
// (1000 t0, F = 0.035): residual/work 4.5e-4 for both (the integration error
// of a moving bed; the reference law on the same run: ~1e-4).
TEST(Ledger, EveryBottomLawCloses) {
  for (const char* law : {"regularised", "kinetic"}) {
    SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/paper_phi080.yaml");
    sf.scene.bottom.law = std::string(law) == "kinetic" ? BottomLaw::Kinetic : BottomLaw::Regularised;
    Engine e(sf.scene);
    e.enableLedger(true);
    e.step(static_cast<int>(std::lround(1000.0 / e.dt())));
    const EnergyLedger L = e.energy();
    ASSERT_GT(L.work_in, 0.0) << law;
    ASSERT_GT(L.dissipated_bottom, 0.0) << law;
    std::printf("%s: residual/work %.3g\n", law, L.residual() / L.work_in);
    EXPECT_LT(std::fabs(L.residual()) / L.work_in, 1e-3) << law;
  }
}

// The drive's work in force mode is F_drag times the intruder's drift per
// step, dt v(t + dt/2) (integrate.cpp, driveWork).  For a free intruder
// (no contact, no bottom friction on it) velocity Verlet gives
// 1/2 M (v_{n+1}^2 - v_n^2) = F dt v_{n+1/2} exactly, so the work equals
// F times the displacement and the kinetic energy gained, to round-off;
// booking F dt with another velocity (v(t), or the dashpots' prediction)
// is off by F^2 dt^2/(2M) a step, 1e-3 of the work here.
TEST(Ledger, FreeIntruderWorkIsForceTimesDriftAndItsKineticEnergy) {
  Scene sc = test::tinyScene(2);
  sc.drive.mode = DriveMode::Force;
  const double F = 0.01;
  sc.drag_force = F;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 1, -0.25 * s.Ly);
  e.rebuildAfterEdit();
  e.enableLedger(true);
  const double x0 = s.intruderXUnwrapped();
  e.step(1000);
  ASSERT_TRUE(e.contacts().empty());
  const EnergyLedger L = e.energy();
  const double X = s.intruderXUnwrapped() - x0, v = s.vx[0], M = s.mass[0];
  ASSERT_GT(X, 1.0);
  EXPECT_NEAR(L.work_in, F * X, 1e-12 * F * X);
  EXPECT_NEAR(L.work_in, 0.5 * M * v * v, 1e-12 * F * X);
  EXPECT_NEAR(L.residual(), 0.0, 1e-12 * F * X);
}
