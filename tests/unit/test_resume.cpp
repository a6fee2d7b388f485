// The one resume policy (io/checkpoint.h resumeRun): run.*, output.* and
// compute.* keys may change, any other key only to the checkpoint's own
// value, and a damaged file is a CheckpointError.
#include <gtest/gtest.h>

#include <cstdio>
#include <fstream>

#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/scene_file.h"

using namespace granular_drag;

namespace {

std::string savedRun(SceneFile& sf) {
  sf.scene.grains.n = 200;
  sf.scene.drag_force = 0.02;
  sf.run.velocity_rate = 3.0;
  Engine e(sf.scene);
  e.step(50);
  const std::string path = std::string(::testing::TempDir()) + "gd_resume.ckpt";
  saveCheckpoint(e, dumpSceneYaml(sf), path);
  return path;
}

}  // namespace

TEST(Resume, KeepsTheCheckpointsSceneAndTakesRunAndOutputOverrides) {
  SceneFile sf;
  const std::string path = savedRun(sf);
  Resumed r = resumeRun(path, {"output.stress_rate=0.5", "run.time=10"});
  EXPECT_EQ(r.engine->stepCount(), 50u);
  EXPECT_EQ(r.scene.scene.grains.n, 200);
  EXPECT_DOUBLE_EQ(r.scene.run.velocity_rate, 3.0);  // the checkpoint's, not the default
  EXPECT_DOUBLE_EQ(r.scene.run.stress_rate, 0.5);
  EXPECT_DOUBLE_EQ(r.scene.run.time, 10.0);
  // a physics key set to the checkpoint's own value passes (a launch file
  // reloading the run's scene)
  EXPECT_NO_THROW(resumeRun(path, {"grains.n=200", "drag_force=0.02"}));
  std::remove(path.c_str());
}

TEST(Resume, RefusesAChangedPhysicsKeyNamingIt) {
  SceneFile sf;
  const std::string path = savedRun(sf);
  try {
    resumeRun(path, {"output.stress_rate=0.5", "grains.n=300"});
    FAIL() << "a changed grains.n was accepted";
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("grains.n = 300"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("only run.*, output.* and compute.*"), std::string::npos)
        << e.what();
  }
  EXPECT_THROW(resumeRun(path, {"output.velocity_rate=-1"}), SceneError);  // validated like a new run
  std::remove(path.c_str());
}

// A run checkpointed on one thread count and resumed on another (a bigger
// machine, or a smaller one) continues with the same bits as the run that
// never stopped: the slab kernel from the serial one and back, through the
// list rebuilds of 1500 steps, with the ledger on, and a sleeping bed.
TEST(Resume, TakesAnotherThreadCountAndKeepsTheBits) {
  const std::string path = std::string(::testing::TempDir()) + "gd_resume_threads.ckpt";
  struct Case {
    int saved, resumed;
    bool sleep;  // a sleeping bed keeps its buffered kernel and stored pair forces
  };
  for (const auto& [saved, resumed, sleep] :
       {Case{1, 2, false}, {2, 1, false}, {2, 3, false}, {1, 2, true}}) {
    SceneFile sf;
    sf.scene.grains.n = 1500;
    sf.scene.drag_force = 0.05;
    sf.scene.compute.threads = saved;
    sf.scene.sleep.enabled = sleep;
    sf.scene.sleep.time = 2.0;
    Engine e(sf.scene);
    e.enableLedger(true);
    e.step(500);
    saveCheckpoint(e, dumpSceneYaml(sf), path);
    e.step(1500);
    Resumed r = resumeRun(path, {"compute.threads=" + std::to_string(resumed)});
    EXPECT_EQ(r.scene.scene.compute.threads, resumed);
    EXPECT_EQ(r.engine->scene().compute.threads, resumed);
    r.engine->step(1500);
    EXPECT_EQ(r.engine->stateHash(), e.stateHash())
        << saved << " -> " << resumed << " threads, sleep " << sleep;
    EXPECT_EQ(r.engine->sleepingCount(), e.sleepingCount());
    if (sleep) {
      EXPECT_GT(e.sleepingCount(), 0);
    }
    EXPECT_EQ(r.engine->energy().dissipated_normal, e.energy().dissipated_normal);
    EXPECT_GT(e.profile().rebuilds, 3);
  }
  std::remove(path.c_str());
}

TEST(Resume, DamagedFileIsACheckpointError) {
  SceneFile sf;
  const std::string path = savedRun(sf);
  {
    std::fstream f(path, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(100);
    f.write("garbage", 7);
  }
  EXPECT_THROW(resumeRun(path, {}), CheckpointError);
  EXPECT_THROW(resumeRun(path + ".missing", {}), CheckpointError);
  std::remove(path.c_str());
}
