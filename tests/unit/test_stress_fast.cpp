// The fast stress window (StressMethod::kFast: fine-grid deposit, one
// separable smoothing per window) against the exact per-snapshot Gaussian
// deposit (kExact, the reference), on a real bed: a packed scene dragged
// past yield, several snapshots averaged.
//
// Targets (issue 12, item 1): at the defaults (the paper scene's bed, cell
// 1 d, w = 2 d) the fast field differs from the exact one by at most 1e-3
// of the field's largest |value| (per component, contact and kinetic
// parts), and its integral
// equals the virial to round-off.  The figures are printed (the measured
// error quoted in docs/PERFORMANCE.md).
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <vector>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/observables.h"
#include "granular_drag/core/scheduler.h"

using namespace granular_drag;

namespace {

Scene smallBed() {
  Scene sc;
  sc.grains.n = 400;
  sc.drag_force = 0.05;
  return sc;
}

// The default scene's bed (2000 grains, as config/paper_phi080.yaml): its
// grid is the one the default run builds (cell fitted to the box: 1.0037 d)
Scene defaultBed() {
  Scene sc;
  sc.drag_force = 0.05;
  return sc;
}

// The fine nodes per cell the fast method builds for spec g
int fineNodesPerCell(const Engine& e, const StressGridSpec& g) {
  StressField f;
  f.reset(g, StressMethod::kFast);
  f.accumulate(e);
  return f.fine.M;
}

struct Pair {
  StressField exact, fast;
};

// Accumulates `snaps` snapshots, `every` steps apart, into both methods; the
// virials of all snapshots summed into cv/kv.
Pair window(Engine& e, const StressGridSpec& g, int snaps, int every, std::array<double, 4>& cv,
            std::array<double, 4>& kv, int* most_batched = nullptr) {
  StressField ex, fa;
  ex.reset(g, StressMethod::kExact);
  fa.reset(g, StressMethod::kFast);
  cv = {0, 0, 0, 0};
  kv = {0, 0, 0, 0};
  for (int k = 0; k < snaps; ++k) {
    e.step(every, true);
    ex.accumulate(e);
    fa.accumulate(e);
    if (most_batched) *most_batched = std::max(*most_batched, fa.fine.batched);
    const auto c = totalContactVirial(e), v = totalKineticVirial(e);
    for (int a = 0; a < 4; ++a) {
      cv[a] += c[a];
      kv[a] += v[a];
    }
  }
  return {ex.averaged(), fa.averaged()};
}

const std::vector<double>& comp(const StressField& f, int k) {
  const std::vector<double>* v[8] = {&f.c_xx, &f.c_xy, &f.c_yx, &f.c_yy, &f.k_xx, &f.k_xy, &f.k_yx, &f.k_yy};
  return *v[k];
}

// max |fast - exact| / max |exact| over the nodes of component k
double relError(const Pair& p, int k) {
  const auto &a = comp(p.exact, k), &b = comp(p.fast, k);
  double emax = 0, vmax = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    emax = std::max(emax, std::fabs(a[i] - b[i]));
    vmax = std::max(vmax, std::fabs(a[i]));
  }
  return vmax > 0 ? emax / vmax : emax;
}

}  // namespace

TEST(StressFast, MatchesTheExactFieldAtTheDefaults) {
  Engine e(defaultBed());
  e.step(2000);  // moving
  const StressGridSpec g = StressGridSpec::wholeBox(e.state(), 1.0, 2.0);
  // the cell is fitted to the box, a hair above 1 d; the rule delta <= w/6
  // within 5 % (stress_fine.cpp) keeps M = 3 for it
  const int M = fineNodesPerCell(e, g);
  EXPECT_GT(g.cell, 1.0);
  EXPECT_EQ(M, 3);
  std::printf("[ measured ] default grid: %d x %d cells of %.5f d, M = %d\n", g.nx, g.ny, g.cell, M);
  std::array<double, 4> cv, kv;
  const Pair p = window(e, g, 6, 37, cv, kv);
  ASSERT_TRUE(p.fast.fastActive());
  double worst = 0;
  const char* names[8] = {"c_xx", "c_xy", "c_yx", "c_yy", "k_xx", "k_xy", "k_yx", "k_yy"};
  for (int k = 0; k < 8; ++k) {
    const double r = relError(p, k);
    worst = std::max(worst, r);
    std::printf("[ measured ] fast vs exact, %s: max |diff| / max |exact| = %.2e\n", names[k], r);
    EXPECT_LE(r, 1e-3) << names[k];
  }
  std::printf("[ measured ] worst component: %.2e (target 1e-3)\n", worst);
  // the integral is the virial (averaged over the snapshots) to round-off
  for (int a = 0; a < 4; ++a) {
    EXPECT_NEAR(p.fast.integral(comp(p.fast, a)), cv[a] / 6,
                1e-11 * (std::fabs(cv[0]) + std::fabs(cv[3])) / 6)
        << a;
    EXPECT_NEAR(p.fast.integral(comp(p.fast, 4 + a)), kv[a] / 6,
                1e-11 * (std::fabs(kv[0]) + std::fabs(kv[3])) / 6)
        << a;
  }
}

TEST(StressFast, FastIsInEffectAtTheDefaultsAndFallsBackWhenUnresolved) {
  Engine e(smallBed());
  StressField f;
  f.reset(StressGridSpec::wholeBox(e.state(), 1.0, 2.0), StressMethod::kFast);
  EXPECT_TRUE(f.fastActive());
  f.reset(StressGridSpec::wholeBox(e.state(), 1.0, 0.4), StressMethod::kFast);  // w < h/2
  EXPECT_FALSE(f.fastActive());
  f.reset(StressGridSpec::wholeBox(e.state(), 1.0, 2.0), StressMethod::kExact);
  EXPECT_FALSE(f.fastActive());
}

// The work estimate the tool's limit reads follows the method in effect:
// 9 fine nodes x 4 components a term where kFast applies, the exact
// window's (2 rc + 2)^2 x 4 where it falls back (here w < h/2: rc = 2).
TEST(StressFast, TheCostEstimateFollowsTheMethodInEffect) {
  StressGridSpec g;
  g.nx = g.ny = 50;
  g.cell = 1.0;
  g.kernel_width = 2.0;
  const StressCost fast = stressCost(g, StressMethod::kFast, 1000);
  EXPECT_EQ(fast.per_snapshot, 1000.0 * 36);
  EXPECT_GT(fast.per_window, 0);
  const StressCost exact = stressCost(g, StressMethod::kExact, 1000);
  EXPECT_EQ(exact.per_snapshot, 1000.0 * 14 * 14 * 4);  // rc = ceil(3 w / h) = 6
  g.kernel_width = 0.4;
  EXPECT_EQ(stressCost(g, StressMethod::kFast, 1000).per_snapshot, 1000.0 * 6 * 6 * 4);  // ceil(1.2) = 2
}

TEST(StressFast, OtherResolvedSettingsStayWithinTarget) {
  // coarser and finer cells, a wider kernel, and an intruder-frame grid
  // (not periodic: cut at all four edges)
  Engine e(smallBed());
  e.step(2000);
  struct Case {
    double cell, width;
    bool frame;
    bool cut = false;  // a 20 d grid inside the box, cut at its edges, of exactly this cell
  };
  // (cut, cell 1.049 / w 2: delta = w/5.72, at the edge of the rule's 5 %
  // slack, stress_fine.cpp)
  for (const Case c : {Case{0.5, 1.0, false}, Case{1.0, 1.0, false}, Case{1.0, 0.6, false},
                       Case{2.0, 5.0, false}, Case{1.049, 2.0, false, true}, Case{1.0, 2.0, true}}) {
    StressGridSpec g = StressGridSpec::wholeBox(e.state(), c.cell, c.width);
    if (c.frame) {
      g.intruder_frame = true;
      g.nx = g.ny = static_cast<int>(30 / c.cell);
      g.origin_x = g.origin_y = -0.5 * g.nx * g.cell;
    }
    if (c.cut) {
      g.cell = c.cell;
      g.nx = g.ny = static_cast<int>(20 / c.cell);
      g.origin_x = g.origin_y = -0.5 * g.nx * g.cell;
    }
    const int M = fineNodesPerCell(e, g);
    std::array<double, 4> cv, kv;
    const Pair p = window(e, g, 3, 29, cv, kv);
    EXPECT_TRUE(p.fast.fastActive());
    double worst = 0;
    for (int k = 0; k < 8; ++k) worst = std::max(worst, relError(p, k));
    std::printf("[ measured ] cell %.3f width %.1f%s (M = %d, delta = w/%.2f): worst component %.2e\n",
                g.cell, c.width,
                c.frame ? " (intruder frame)"
                : c.cut ? " (cut)"
                        : "",
                M, c.width * M / g.cell, worst);
    for (int k = 0; k < 8; ++k)
      EXPECT_LE(relError(p, k), 1e-3)
          << "cell " << c.cell << " width " << c.width << " frame " << c.frame << " comp " << k;
    if (!c.frame && !c.cut) {
      for (int a = 0; a < 4; ++a)
        EXPECT_NEAR(p.fast.integral(comp(p.fast, a)), cv[a] / 3,
                    1e-11 * (std::fabs(cv[0]) + std::fabs(cv[3])))
            << a;
    }
  }
}

TEST(StressFast, SchedulerWindowsAgreeWithTheExactMethod) {
  // the run loop's windows, fast (default) against exact, same engine path
  Scene sc = smallBed();
  Engine e1(sc), e2(sc);
  OutputRates fast, exact;
  fast.stress_rate = exact.stress_rate = 0.2;
  fast.stress_sample_rate = exact.stress_sample_rate = 2.0;
  exact.stress_method = StressMethod::kExact;
  EXPECT_EQ(fast.stress_method, StressMethod::kFast);  // the default
  Scheduler s1(e1, fast), s2(e2, exact);
  int windows = 0;
  while (windows < 2) {
    const StopEvents a = s1.advance(e1, Wants{});
    const StopEvents b = s2.advance(e2, Wants{});
    ASSERT_EQ(a.stress, b.stress);
    if (!a.stress) continue;
    ++windows;
    const StressField& f = s1.stressWindow().grid;
    const StressField& x = s2.stressWindow().grid;
    ASSERT_EQ(s1.stressWindow().samples, s2.stressWindow().samples);
    EXPECT_TRUE(f.fine.contact.empty());  // the published copy carries no fine grid
    double emax = 0, vmax = 0;
    for (size_t i = 0; i < x.c_xx.size(); ++i) {
      emax = std::max(emax, std::fabs(f.c_xx[i] - x.c_xx[i]) + std::fabs(f.c_yy[i] - x.c_yy[i]));
      vmax = std::max(vmax, std::fabs(x.c_xx[i]) + std::fabs(x.c_yy[i]));
    }
    EXPECT_LE(emax, 1e-3 * vmax);
  }
}

TEST(StressFast, BatchedDepositsAcrossFlushesMatchTheExactField) {
  // 70 snapshots: full batches (batchFull, stress_fine.h: ~24 snapshots of
  // this bed's terms a batch) put on the grid by accumulate(), the rest
  // still batched when averaged() smooths; all must be on the grid
  Engine e(smallBed());
  e.step(2000);
  const StressGridSpec g = StressGridSpec::wholeBox(e.state(), 1.0, 2.0);
  std::array<double, 4> cv, kv;
  int most_batched = 0;
  const int snaps = 70;
  const Pair p = window(e, g, snaps, 7, cv, kv, &most_batched);
  EXPECT_GT(most_batched, 1);      // batched ...
  EXPECT_LT(most_batched, snaps);  // ... and flushed before the end
  double worst = 0;
  for (int k = 0; k < 8; ++k) {
    worst = std::max(worst, relError(p, k));
    EXPECT_LE(relError(p, k), 1e-3) << k;
  }
  std::printf(
      "[ measured ] %d snapshots (at most %d batched, flushed and a remainder): worst component %.2e\n",
      snaps, most_batched, worst);
  for (int a = 0; a < 4; ++a) {
    EXPECT_NEAR(p.fast.integral(comp(p.fast, a)), cv[a] / snaps,
                1e-11 * (std::fabs(cv[0]) + std::fabs(cv[3])) / snaps)
        << a;
    EXPECT_NEAR(p.fast.integral(comp(p.fast, 4 + a)), kv[a] / snaps,
                1e-11 * (std::fabs(kv[0]) + std::fabs(kv[3])) / snaps)
        << a;
  }
}

TEST(StressFast, ResetDiscardsTheSnapshotsStillBatched) {
  // 3 snapshots batched (not yet on the grid), reset, 2 more: the field is
  // that of the 2 alone, bit for bit that of a fresh field given the same 2
  Engine e(smallBed());
  e.step(2000, true);
  const StressGridSpec g = StressGridSpec::wholeBox(e.state(), 1.0, 2.0);
  StressField a, b;
  a.reset(g, StressMethod::kFast);
  for (int k = 0; k < 3; ++k) {
    e.step(5, true);
    a.accumulate(e);
  }
  a.reset(g);
  b.reset(g, StressMethod::kFast);
  for (int k = 0; k < 2; ++k) {
    e.step(5, true);
    a.accumulate(e);
    b.accumulate(e);
  }
  const StressField fa = a.averaged(), fb = b.averaged();
  ASSERT_EQ(fa.samples, fb.samples);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(comp(fa, k), comp(fb, k)) << k;
}

TEST(StressFast, BucketsThatOutgrowTheirFirstSizeKeepEveryTerm) {
  // The buckets are sized from the first snapshot (stress_fine.cpp,
  // sizeBuckets); here that snapshot has no contacts (nothing recorded yet),
  // so the contact buckets fill up and grow, moving the arena, while terms
  // are batched.  The field must be bit for bit that of buckets sized from
  // a snapshot with contacts (the same bed, recorded), which did not grow.
  Engine e(smallBed()), twin(smallBed());
  e.step(2000);  // unrecorded: no contacts
  ASSERT_TRUE(e.contacts().empty());
  twin.step(2000, true);
  ASSERT_FALSE(twin.contacts().empty());
  const StressGridSpec g = StressGridSpec::wholeBox(e.state(), 1.0, 2.0);
  StressField a, b;
  a.reset(g, StressMethod::kFast);
  b.reset(g, StressMethod::kFast);
  b.accumulate(twin);  // b's buckets sized from the twin's contacts ...
  b.reset(g);          // ... and kept, empty, for the window below
  const size_t b_size = b.fine.arena.size();
  a.accumulate(e);
  b.accumulate(e);
  const size_t a_size = a.fine.arena.size();
  ASSERT_LT(a_size, b_size);
  for (int k = 0; k < 30; ++k) {
    e.step(5, true);
    a.accumulate(e);
    b.accumulate(e);
  }
  EXPECT_GT(a.fine.arena.size(), a_size);  // a's buckets grew
  EXPECT_EQ(b.fine.arena.size(), b_size);  // b's did not
  const StressField fa = a.averaged(), fb = b.averaged();
  ASSERT_EQ(a.samples, 31);
  for (int k = 0; k < 8; ++k) EXPECT_EQ(comp(fa, k), comp(fb, k)) << k;
  double peak = 0;
  for (double v : fa.c_xx) peak = std::max(peak, std::fabs(v));
  EXPECT_GT(peak, 0.0);  // the contacts are on the grid
}

TEST(StressFast, ClosingAWindowMatchesAveragingThenResetting) {
  // closeWindowInto zeroes the fine rows as the smoothing finishes with them
  // (the scheduler's path); averagedInto + reset zeroes them afterwards.
  // Two windows each way: the same fields, bit for bit, so the first
  // window's close left nothing behind in the second.
  Engine e(smallBed());
  e.step(2000, true);
  const StressGridSpec g = StressGridSpec::wholeBox(e.state(), 1.0, 2.0);
  StressField closing, plain, out_c, out_p;
  closing.reset(g, StressMethod::kFast);
  plain.reset(g, StressMethod::kFast);
  for (int w = 0; w < 2; ++w) {
    for (int k = 0; k < 12; ++k) {
      e.step(7, true);
      closing.accumulate(e);
      plain.accumulate(e);
    }
    closing.closeWindowInto(out_c);
    plain.averagedInto(out_p);
    plain.reset(g);
    EXPECT_EQ(closing.samples, 0);
    for (int k = 0; k < 8; ++k)
      EXPECT_EQ(comp(out_c, k), comp(out_p, k)) << "window " << w << ", component " << k;
  }
  for (double v : closing.fine.contact) ASSERT_EQ(v, 0.0);  // the accumulators are zero again
  for (double v : closing.fine.kinetic) ASSERT_EQ(v, 0.0);
}
