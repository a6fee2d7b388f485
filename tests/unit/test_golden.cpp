// Behaviour preserved across refactors: the two paper scenes' state hashes
// after 10^4 steps (force mode, F = 0.025, threads 1, ledger on as the tool
// runs it) are pinned, and so are their ledgers' bits (pinned 2026-12-23
// from 58101a3, before the ledger's kicks were vectorised).  A change of this number is a change of the
// physics or of the order of floating-point operations; a commit that changes it must say why.  Built without
// -march=native (GD_NATIVE), where FMA contraction would change the low bits.
#include <gtest/gtest.h>

#include <cstdio>
#include <vector>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/hash.h"
#include "granular_drag/core/observables.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

// The reference reading (mass-weighted, exact static bottom friction: the
// engine's own defaults) pins the engine; the paper reading (the quick
// start's default scene) pins the regularised per-grain plate as well.
// The state hash, and a hash of the ledger's accumulated terms (work_in and
// every dissipation: sums in a fixed order, which the state does not see).
struct GoldenHashes {
  uint64_t state, ledger;
};

GoldenHashes hashAfter1e4Steps(const char* file) {
  SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/" + file);
  Engine e(sf.scene);
  e.enableLedger(sf.run.ledger);
  e.step(10000);
  const EnergyLedger L = e.energy();
  const double terms[] = {
      L.work_in,           L.dissipated_normal, L.dissipated_tangential, L.dissipated_sliding,
      L.dissipated_bottom, L.dissipated_sleep};
  const GoldenHashes h{e.stateHash(), fnv1a(terms, sizeof terms, kFnvOffset)};
  std::printf("%s, 10^4 steps: state hash 0x%016llx, ledger hash 0x%016llx\n", file,
              static_cast<unsigned long long>(h.state), static_cast<unsigned long long>(h.ledger));
  return h;
}

TEST(Golden, ReferenceSceneStateHashAfter1e4Steps) {
#ifdef __FMA__
  GTEST_SKIP() << "built with FMA (GD_NATIVE): the pinned hash is for the portable build";
#endif
  const GoldenHashes h = hashAfter1e4Steps("reference_phi080.yaml");
  EXPECT_EQ(h.state, 0xd4498deb3a9641b1ULL);
  EXPECT_EQ(h.ledger, 0x1d53f6092c1f6234ULL);
}

TEST(Golden, PaperSceneStateHashAfter1e4Steps) {
#ifdef __FMA__
  GTEST_SKIP() << "built with FMA (GD_NATIVE): the pinned hash is for the portable build";
#endif
  const GoldenHashes h = hashAfter1e4Steps("paper_phi080.yaml");
  EXPECT_EQ(h.state, 0x86177ee3de13d0a6ULL);
  EXPECT_EQ(h.ledger, 0xed66cd593b89d97bULL);
}

// The fast stress window (fine-grid deposit, batches, smoothing; kFast, the
// default) of the paper scene, pinned bit for bit: its loops are compiled
// once per instruction set (src/core/simd_clones.h), and every clone must
// give these bits, as the kernel's must give the state hashes above.
TEST(Golden, PaperSceneStressWindowHash) {
#ifdef __FMA__
  GTEST_SKIP() << "built with FMA (GD_NATIVE): the pinned hash is for the portable build";
#endif
  SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/paper_phi080.yaml");
  sf.scene.drag_force = 0.05;  // moving
  Engine e(sf.scene);
  e.step(2000);
  StressField f;
  f.reset(StressGridSpec::wholeBox(e.state(), 1.0, 2.0), StressMethod::kFast);
  for (int k = 0; k < 12; ++k) {  // two full batches and a remainder
    e.step(34, true);
    f.accumulate(e);
  }
  const StressField a = f.averaged();
  uint64_t h = kFnvOffset;  // over the eight arrays' bits
  for (const std::vector<double>* v :
       {&a.c_xx, &a.c_xy, &a.c_yx, &a.c_yy, &a.k_xx, &a.k_xy, &a.k_yx, &a.k_yy})
    h = fnv1a(v->data(), v->size() * sizeof(double), h);
  std::printf("paper_phi080.yaml, stress window of 12 snapshots: hash 0x%016llx\n",
              static_cast<unsigned long long>(h));
  EXPECT_EQ(h, 0x1fe86d6d6333b668ULL);
}

}  // namespace granular_drag
