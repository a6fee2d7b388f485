// sleep.enabled: resting grains fall asleep, wake when pushed, the ledger
// stays balanced, and the run is deterministic.
#include <gtest/gtest.h>

#include <cmath>

#include "granular_drag/core/engine.h"
#include "granular_drag/io/scene_file.h"
#include "test_util.h"

using namespace granular_drag;

namespace {
Scene bed(bool sleep) {
  Scene sc;
  sc.grains.n = 8000;  // a bed large enough that its far part rests
  sc.drag_force = 0.05;
  sc.sleep.enabled = sleep;
  sc.sleep.time = 2.0;
  return sc;
}
}  // namespace

TEST(Sleep, RestingGrainsSleepAndLedgerBalances) {
  Engine e(bed(true));
  e.enableLedger(true);
  e.step(static_cast<int>(100.0 / e.dt()));
  const int n = e.state().n_grains;
  EXPECT_GT(e.sleepingCount(), n / 4);  // most of the bed rests under bottom friction
  EXPECT_LT(e.sleepingCount(), n);      // the intruder's neighbourhood moves
  const EnergyLedger L = e.energy();
  EXPECT_GE(L.dissipated_sleep, 0.0);
  EXPECT_LT(std::fabs(L.relativeResidual()), 2e-3);
  // sleepers do not move and have no velocity
  const State& s = e.state();
  for (int i = 1; i < s.mobileEnd(); ++i)
    if (e.asleep()[i]) {
      ASSERT_EQ(s.vx[i], 0.0);
      ASSERT_EQ(s.w[i], 0.0);
    }
}

TEST(Sleep, PushedSleeperWakes) {
  Engine e(bed(true));
  e.step(static_cast<int>(50.0 / e.dt()));
  int i = -1;
  for (int k = 1; k < e.state().mobileEnd(); ++k)
    if (e.asleep()[k]) {
      i = k;
      break;
    }
  ASSERT_GT(i, 0);
  const double x0 = e.state().x[i];
  e.setExternalForce(i, 0.01, 0.0);  // far above mu_b m g
  e.step(50);
  EXPECT_FALSE(e.asleep()[i]);
  EXPECT_GT(e.state().vx[i], 0.0);
  EXPECT_NE(e.state().x[i], x0);
}

TEST(Sleep, Deterministic) {
  Engine a(bed(true)), b(bed(true));
  a.step(1500);
  b.step(1500);
  EXPECT_EQ(a.stateHash(), b.stateHash());
}

TEST(Sleep, OffByDefaultAndValidated) {
  Scene sc;
  EXPECT_FALSE(sc.sleep.enabled);
  EXPECT_EQ(sc.compute.threads, 1);
  sc.sleep.velocity = -1;
  EXPECT_THROW(sc.validate(), SceneError);
  sc = Scene{};
  sc.compute.threads = 0;
  EXPECT_THROW(sc.validate(), SceneError);
}

// A pinned state hash of a sleeping run, so that no change to the sleeping
// paths goes unnoticed: `granular_drag_sim --scene config/paper_phi080.yaml
// --set grains.n=8000 --drag-force 0.05 --time 150 --set sleep.time=2
// --set sleep.enabled=true` with the scene file's ledger setting.  History:
// 0xf80c31dc28115e30 was d8b6992's (before the active set, which only
// skips work whose result is known and kept it bit for bit, as did the
// incremental list build); the value below came with the two changes to
// the model of issue 12 item 3: frozen pair forces carried through list
// rebuilds (no longer re-evaluated) and sleep.start_asleep (docs/PERFORMANCE.md,
// "Sleeping grains").  About 40 % of the bed is asleep by the end.
TEST(Sleep, PinnedStateHash) {
#ifdef __FMA__
  GTEST_SKIP() << "built with FMA (GD_NATIVE): the pinned hash is for the portable build";
#endif
  SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/paper_phi080.yaml");
  sf.scene.grains.n = 8000;
  sf.scene.drag_force = 0.05;
  sf.scene.sleep.enabled = true;
  sf.scene.sleep.time = 2.0;
  Engine e(sf.scene);
  e.enableLedger(sf.run.ledger);
  e.step(static_cast<int>(std::llround(150.0 / e.dt())));
  EXPECT_GT(e.sleepingCount(), e.state().n_grains / 4);
  EXPECT_EQ(e.stateHash(), 0x9d361dc5b8a49193ULL) << std::hex << e.stateHash();
}

// sleep.start_asleep: the packed bed counts as calm already, so its calm
// grains sleep after the first step; without it none can before sleep.time.
TEST(Sleep, PackedBedStartsAsleep) {
  for (const bool start : {true, false}) {
    Scene sc = bed(true);
    sc.sleep.start_asleep = start;
    Engine e(sc);
    e.step(1);
    if (start)
      EXPECT_GT(e.sleepingCount(), e.state().n_grains / 2);
    else
      EXPECT_EQ(e.sleepingCount(), 0);
  }
}

// A frozen pair's stored force stands across list rebuilds: a sleeper whose
// list neighbours (before and after) slept throughout keeps its force bit
// for bit, however often the list was rebuilt around the movers.
TEST(Sleep, FrozenForcesStandAcrossRebuilds) {
  Scene sc = bed(true);
  sc.sleep.start_asleep = false;  // grains fall asleep from motion, with a stored dashpot part
  Engine e(sc);
  e.step(static_cast<int>(3.0 / e.dt()));  // just after the first grains fell asleep
  const State& s = e.state();
  const int n = s.size();
  const std::vector<double> fx0 = s.fx, fy0 = s.fy, tq0 = s.tq;
  std::vector<uint8_t> always(e.asleep().begin(), e.asleep().end());
  auto neighbours = [&](std::vector<std::vector<int>>& nb) {
    const NeighborList& nl = e.neighbors();
    for (int i = 0; i < n; ++i)
      for (int k = nl.start[i]; k < nl.start[i + 1]; ++k) {
        nb[i].push_back(nl.nbr[k]);
        nb[nl.nbr[k]].push_back(i);
      }
  };
  std::vector<std::vector<int>> nb(n);
  neighbours(nb);
  const int r0 = e.profile().rebuilds;
  for (int k = 0; k < static_cast<int>(60.0 / e.dt()); ++k) {
    e.step(1);
    for (int i = 0; i < n; ++i) always[i] &= e.asleep()[i];
  }
  ASSERT_GE(e.profile().rebuilds - r0, 2);
  neighbours(nb);
  int checked = 0;
  for (int i = 1; i < s.mobileEnd(); ++i) {
    if (!always[i]) continue;
    bool quiet = true;
    for (int j : nb[i]) quiet &= always[j] != 0;
    if (!quiet) continue;
    ++checked;
    ASSERT_EQ(s.fx[i], fx0[i]) << i;
    ASSERT_EQ(s.fy[i], fy0[i]) << i;
    ASSERT_EQ(s.tq[i], tq0[i]) << i;
  }
  EXPECT_GT(checked, 100);
}

// The rebuild test over the awake grains only (NeighborList::update with
// movers) gives the full test's answer whenever the others have not moved,
// and misses a particle left out of it (so the engine must pass every grain
// that moves).
TEST(Sleep, RebuildTestOverMoversMatchesTheFullOne) {
  Scene sc;
  sc.grains.n = 500;
  Engine e(sc);
  State s = e.state();
  NeighborList a = e.neighbors(), b = e.neighbors();
  const std::vector<int32_t> movers = {3, 7};
  EXPECT_FALSE(a.update(s));
  EXPECT_FALSE(b.update(s, movers));
  s.x[7] += 0.2;  // > skin/2 = 0.15
  EXPECT_TRUE(a.update(s));
  EXPECT_TRUE(b.update(s, movers));
  s.x[9] += 0.2;  // not a mover: the full test sees it, the movers' test cannot
  EXPECT_TRUE(a.update(s));
  EXPECT_FALSE(b.update(s, movers));
  s.y[0] += 0.2;  // the intruder is always tested
  EXPECT_TRUE(b.update(s, movers));
}

// The incremental rebuild (neighbors.h), which a sleeping bed's list takes
// when few particles moved, is the full build bit for bit: the same rows,
// the same carried history, the same old indices.  A share of movers above
// 1 / kIncrementalShare falls back to the full build.
TEST(NeighborList, IncrementalIsTheFullBuild) {
  Scene sc;
  sc.grains.n = 3000;
  Engine e(sc);
  State s = e.state();
  NeighborList full = e.neighbors(), inc = e.neighbors();
  full.setIncremental(false);
  inc.setIncremental(true);
  for (NeighborList* l : {&full, &inc}) {
    l->setTrackCarry(true);
    for (size_t k = 0; k < l->history.size(); ++k) l->history[k] = 1e-3 * static_cast<double>(k % 97 + 1);
  }
  uint64_t rng = 12345;
  auto uniform = [&] {
    rng = rng * 6364136223846793005ULL + 1442695040888963407ULL;
    return static_cast<double>(rng >> 11) * 0x1.0p-53;
  };
  for (const double share : {0.05, 0.02, 0.6}) {
    for (int i = 1; i < s.mobileEnd(); ++i)
      if (uniform() < share) {
        s.x[i] += 0.8 * (uniform() - 0.5);  // up to 0.4 d: pairs are made and lost
        s.y[i] += 0.8 * (uniform() - 0.5);
        if (s.x[i] > 0.5 * s.Lx) s.x[i] -= s.Lx;
        if (s.x[i] < -0.5 * s.Lx) s.x[i] += s.Lx;
      }
    s.x[0] += 0.1;
    ASSERT_TRUE(full.update(s, true));
    ASSERT_TRUE(inc.update(s, true));
    EXPECT_FALSE(full.lastBuildIncremental());
    EXPECT_EQ(inc.lastBuildIncremental(), share < 0.25) << share;
    EXPECT_EQ(full.start, inc.start) << share;
    EXPECT_EQ(full.nbr, inc.nbr) << share;
    EXPECT_EQ(full.history, inc.history) << share;
    EXPECT_EQ(full.carriedFrom(), inc.carriedFrom()) << share;
    EXPECT_EQ(full.newPairs(), inc.newPairs()) << share;
    size_t fresh = 0;
    for (int32_t k : full.carriedFrom()) fresh += k < 0;
    EXPECT_EQ(full.newPairs().size(), fresh) << share;
    // the list is right, not only equal: every pair within reach is listed
    int within = 0;
    for (int i = 1; i < s.size(); ++i)
      for (int j = i + 1; j < s.size(); ++j) {
        if (i >= s.mobileEnd() && j >= s.mobileEnd()) continue;
        const double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
        const double cut = s.radius[i] + s.radius[j] + full.skin();
        within += dx * dx + dy * dy < cut * cut;
      }
    EXPECT_EQ(static_cast<int>(full.nbr.size()) - (full.start[1] - full.start[0]), within) << share;
    int carried = 0;
    for (int32_t k : inc.carriedFrom()) carried += k >= 0;
    EXPECT_GT(carried, 0);
    EXPECT_LT(carried, static_cast<int>(inc.nbr.size()));
  }
}

// Sleeping holds a grain only while its force is below what the plate holds
// (bottom.h): mu_b m g, or mu_b g for every grain with bottom.mass_weighted
// = false (docs/physics.md, "Two readings").  Two large grains (m = 1.96)
// pressed together by kn delta0 = 1.5 mu_b g on the per-grain law: the
// plate cannot hold them (its limit is mu_b g), so they stay awake and push
// apart, at (kn delta - mu_b g)/m each, until kn delta is about mu_b g
// (delta = 2/3 delta0; measured 0.673 delta0), where they come to rest,
// still touching (the spring's energy, kn delta0^2/2, cannot carry them
// far against the plate), and sleep.  A sleep test that took mu_b m g
// (> kn delta0) for the per-grain limit did not hold them there.
TEST(Sleep, PerGrainLawHoldsOnlyMuBGAgainstAContact) {
  const double g = 1e-4, mu_b = 0.3;
  Scene sc = test::tinyScene(3, g);
  sc.grains.small_fraction = 0.0;  // all large
  sc.bottom.mu_b = mu_b;
  sc.bottom.mass_weighted = false;
  sc.sleep.enabled = true;
  sc.sleep.time = 0.1;
  Engine e(sc);
  State& s = e.mutableState();
  test::parkGrains(s, 3, -0.25 * s.Ly);
  ASSERT_DOUBLE_EQ(s.mass[1], 1.96);
  const double delta0 = 1.5 * mu_b * g / sc.contact.kn, d = 2 * s.radius[1] - delta0;
  s.x[1] = -0.5 * d;
  s.x[2] = 0.5 * d;
  s.y[1] = s.y[2] = 0.25 * s.Ly;
  e.rebuildAfterEdit();
  e.step(static_cast<int>(20.0 / e.dt()));
  const double delta = 2 * s.radius[1] - (s.x[2] - s.x[1]);
  EXPECT_GT(delta, 0.5 * delta0);
  EXPECT_LT(delta, 0.75 * delta0);
  EXPECT_TRUE(e.asleep()[1] && e.asleep()[2]);  // at rest below the limit: asleep
}
