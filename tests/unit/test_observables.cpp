// Stress observables: the grid integrates to the total virial; sigma_rr on
// the intruder balances the contact force; nothing is recorded unless asked.
#include <gtest/gtest.h>

#include <cmath>
#include <utility>
#include <vector>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/observables.h"
#include "granular_drag/core/pairs.h"
#include "granular_drag/io/summary.h"
#include "test_util.h"

using namespace granular_drag;

namespace {
Engine movingBed() {
  Scene sc;
  sc.drag_force = 0.05;
  Engine e(sc);
  e.step(4000);
  e.step(1, true);
  return e;
}
}  // namespace

TEST(Observables, StressGridIntegratesToTotalVirial) {
  Engine e = movingBed();
  ASSERT_FALSE(e.contacts().empty());
  StressField f;
  f.reset(StressGridSpec::wholeBox(e.state(), 1.0, 2.0));
  f.accumulate(e);
  auto cv = totalContactVirial(e);
  auto kv = totalKineticVirial(e);
  const std::vector<double>* c[4] = {&f.c_xx, &f.c_xy, &f.c_yx, &f.c_yy};
  const std::vector<double>* k[4] = {&f.k_xx, &f.k_xy, &f.k_yx, &f.k_yy};
  for (int a = 0; a < 4; ++a) {
    EXPECT_NEAR(f.integral(*c[a]), cv[a], 1e-9 * (std::fabs(cv[0]) + 1e-12)) << a;
    EXPECT_NEAR(f.integral(*k[a]), kv[a], 1e-9 * (std::fabs(kv[0]) + 1e-300)) << a;
  }
  // compression positive: the mean contact pressure is positive
  EXPECT_GT(cv[0] + cv[3], 0.0);
  // symmetric contact stress for central + tangential forces summed: xy ~ yx
  // up to the torque balance; not asserted (grains spin).
}

TEST(Observables, SurfaceStressBalancesTheLoadCell) {
  Engine e = movingBed();
  SurfaceStressAccumulator ss;
  ss.reset(72);
  ss.accumulate(e);
  const auto th = ss.theta();
  const auto sr = ss.sigmaRR();
  double fx = 0, normal_fx = 0;
  for (int b = 0; b < 72; ++b) fx += sr[b] * std::cos(th[b]) * (e.state().radius[0] * 2 * M_PI / 72);
  // the normal part of the grains' force on the intruder, along x
  for (const auto& c : e.contacts()) {
    if (c.i != 0) continue;
    const double r = std::hypot(c.rx, c.ry), nx = c.rx / r, ny = c.ry / r;
    normal_fx += (c.fx * nx + c.fy * ny) * nx;
  }
  // bins use the bin centre's cos(theta): agreement to the binning error
  EXPECT_NEAR(fx, -normal_fx, 0.02 * std::fabs(normal_fx));
  EXPECT_GT(fx, 0.0);  // pushed from the front: compression ahead
}

TEST(Observables, ContactsRecordedOnlyWhenAsked) {
  // Both kernels (serial; buffered, here through sleeping): nothing is
  // recorded until asked; when asked, the last step records exactly its
  // touching pairs; plain steps afterwards leave those records as they are.
  for (bool buffered : {false, true}) {
    Scene sc;
    sc.grains.n = 1000;
    sc.drag_force = 0.05;
    sc.sleep.enabled = buffered;
    Engine e(sc);
    e.step(200, false);
    EXPECT_TRUE(e.contacts().empty()) << "recorded unasked (buffered " << buffered << ")";
    e.step(10, true);
    const std::vector<ContactRecord> rec = e.contacts();
    // the touching pairs of the current state, in list order
    std::vector<std::pair<int, int>> touching;
    forEachContact(PairView(e.state(), e.neighbors()),
                   [&](const ListPair& p) { touching.emplace_back(p.i, p.j); });
    ASSERT_GT(touching.size(), 500u);
    ASSERT_EQ(rec.size(), touching.size()) << "buffered " << buffered;
    for (size_t c = 0; c < rec.size(); ++c) {
      ASSERT_EQ(rec[c].i, touching[c].first);
      ASSERT_EQ(rec[c].j, touching[c].second);
      ASSERT_GE(rec[c].fx * rec[c].rx + rec[c].fy * rec[c].ry, 0.0);  // no attraction: F.(r_i - r_j) >= 0
    }
    // plain steps: the records of the recorded step stand, unchanged
    e.step(50, false);
    ASSERT_EQ(e.contacts().size(), rec.size());
    for (size_t c = 0; c < rec.size(); ++c) {
      ASSERT_EQ(e.contacts()[c].fx, rec[c].fx);
      ASSERT_EQ(e.contacts()[c].cx, rec[c].cx);
    }
  }
}

TEST(Summary, SteadyStateDetectsTransient) {
  std::vector<double> t, v;
  for (int i = 0; i < 2000; ++i) {
    t.push_back(i);
    v.push_back(i < 300 ? 1.0 - i / 300.0 + 0.2 : 0.2 + 0.01 * std::sin(i * 0.7));
  }
  SteadyStats s = steadyState(t, v, -1);
  EXPECT_NEAR(s.mean, 0.2, 2e-3);
  EXPECT_GT(s.transient, 200);
  EXPECT_LT(s.transient, 1000);
  SteadyStats f = steadyState(t, v, 500);
  EXPECT_DOUBLE_EQ(f.transient, 500);
  EXPECT_NEAR(f.mean, 0.2, 1e-3);
  EXPECT_GT(f.stderr_, 0);
}

// A contact record is the force on i, r_i - r_j and the contact point on
// i's surface, c = r_i - a_i n (contact_record.h), where the stress field
// deposits the term (docs/physics.md, "Stress and coarse-graining"): at
// distance a_i from i and r - a_i (inside j, by the overlap) from j.
TEST(Observables, ContactRecordSitsOnTheSurfaceOfI) {
  Scene sc = test::tinyScene(2);
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 3, -0.2 * s.Ly);
  const double ang = 0.6, dist = 0.99;  // overlap 0.01
  s.x[1] = 0.3;
  s.y[1] = 0.25 * s.Ly;
  s.x[2] = s.x[1] - dist * std::cos(ang);
  s.y[2] = s.y[1] - dist * std::sin(ang);
  e.rebuildAfterEdit();
  e.step(1, true);
  ASSERT_EQ(e.contacts().size(), 1u);
  const ContactRecord& c = e.contacts()[0];
  ASSERT_EQ(c.i, 1);
  ASSERT_EQ(c.j, 2);
  const double dx = s.x[1] - s.x[2], dy = s.y[1] - s.y[2], r = std::hypot(dx, dy);
  const double nx = dx / r, ny = dy / r, ai = s.radius[1];
  EXPECT_NEAR(c.rx, dx, 1e-15);
  EXPECT_NEAR(c.ry, dy, 1e-15);
  EXPECT_NEAR(c.cx, s.x[1] - ai * nx, 1e-14);
  EXPECT_NEAR(c.cy, s.y[1] - ai * ny, 1e-14);
  EXPECT_NEAR(std::hypot(c.cx - s.x[2], c.cy - s.y[2]), r - ai, 1e-14);
  // a repulsive normal force, about kn delta along n
  EXPECT_NEAR(c.fx * nx + c.fy * ny, sc.contact.kn * (1.0 - r), 1e-4);
}
