// Behaviour preserved across refactors: the default paper scene's state hash
// after 10^4 steps (force mode, F = 0.025, threads 1, ledger on as the tool
// runs it) is pinned.  A change of this number is a change of the physics or
// of the order of floating-point operations; a commit that changes it must
// say why.  Built without -march=native (GD_NATIVE), where FMA contraction
// would change the low bits.
#include <gtest/gtest.h>

#include <cstdio>

#include "granular_drag/core/engine.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

TEST(Golden, DefaultSceneStateHashAfter1e4Steps) {
#ifdef __FMA__
  GTEST_SKIP() << "built with FMA (GD_NATIVE): the pinned hash is for the portable build";
#endif
  SceneFile sf = loadSceneFile(std::string(GD_SOURCE_DIR) + "/config/paper_phi080.yaml");
  Engine e(sf.scene);
  e.enableLedger(sf.run.ledger);
  e.step(10000);
  const uint64_t h = e.stateHash();
  std::printf("default scene, 10^4 steps: state hash 0x%016llx\n", static_cast<unsigned long long>(h));
  EXPECT_EQ(h, 0xd4498deb3a9641b1ULL);
}

}  // namespace granular_drag
