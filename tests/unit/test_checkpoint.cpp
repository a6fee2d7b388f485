// Checkpoint and restart: a resumed run continues bit-identically.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <iterator>
#include <string>
#include <utility>
#include <vector>

#include "granular_drag/core/hash.h"
#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/file_checks.h"
#include "granular_drag/io/scene_file.h"

using namespace granular_drag;

namespace {
std::string tmpPath(const char* name) { return std::string(::testing::TempDir()) + name; }

std::string readBytes(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
}

void writeBytes(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << bytes;
}

// the checkpoint's trailing checksum (FNV-1a 64 over everything before it)
uint64_t fnv(const std::string& b) { return fnv1a(b.data(), b.size()); }

bool sameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// 300 grains round an intruder of 4 d: quick to pack, every part of a checkpoint present
SceneFile smallBed() {
  SceneFile sf;
  sf.scene.grains.n = 300;
  sf.scene.intruder.diameter = 4;
  return sf;
}
}  // namespace

TEST(Checkpoint, ResumedRunIsBitIdentical) {
  SceneFile sf;
  sf.scene.drag_force = 0.05;  // a moving intruder: contacts open and close, lists rebuild
  Engine a(sf.scene), b(sf.scene);
  a.enableLedger(true);
  b.enableLedger(true);
  a.step(6000);
  b.step(3000);
  const std::string path = tmpPath("gd_ckpt.bin");
  saveCheckpoint(b, dumpSceneYaml(sf), path);
  Restored r = loadCheckpoint(path);
  ASSERT_TRUE(r.engine);
  EXPECT_EQ(r.engine->stateHash(), b.stateHash());
  r.engine->step(3000);
  EXPECT_EQ(r.engine->stateHash(), a.stateHash());
  EXPECT_EQ(r.engine->stepCount(), a.stepCount());
  EXPECT_DOUBLE_EQ(r.engine->time(), a.time());
  EXPECT_DOUBLE_EQ(r.engine->energy().residual(), a.energy().residual());
  EXPECT_DOUBLE_EQ(r.engine->intruder().x, a.intruder().x);
  std::remove(path.c_str());
}

TEST(Checkpoint, SleepingBedResumesBitIdentically) {
  SceneFile sf;
  sf.scene.drag_force = 0.05;
  sf.scene.sleep.enabled = true;
  Engine a(sf.scene), b(sf.scene);
  a.step(6000);
  b.step(3000);
  ASSERT_GT(b.sleepingCount(), 0);
  const std::string path = tmpPath("gd_ckpt_sleep.bin");
  saveCheckpoint(b, dumpSceneYaml(sf), path);
  Restored r = loadCheckpoint(path);
  EXPECT_EQ(r.engine->sleepingCount(), b.sleepingCount());
  r.engine->step(3000);
  EXPECT_EQ(r.engine->stateHash(), a.stateHash());
  EXPECT_EQ(r.engine->sleepingCount(), a.sleepingCount());
  std::remove(path.c_str());
}

TEST(Checkpoint, DriveAndCommandsSurvive) {
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  a.command(DriveMode::Velocity, 0.03);
  a.step(500);
  const std::string path = tmpPath("gd_ckpt2.bin");
  saveCheckpoint(a, dumpSceneYaml(sf), path);
  Restored r = loadCheckpoint(path);
  EXPECT_EQ(r.engine->driveMode(), DriveMode::Velocity);
  EXPECT_DOUBLE_EQ(r.engine->driveVelocity(), 0.03);
  a.step(200);
  r.engine->step(200);
  EXPECT_EQ(r.engine->stateHash(), a.stateHash());
  std::remove(path.c_str());
}

// The intruder's integrated rotation angle (intruder/pose, the Step and
// Advance replies' theta) survives a save and resume bit for bit, and keeps
// integrating exactly as in a run that never stopped.
TEST(Checkpoint, IntruderAngleSurvivesBitForBit) {
  SceneFile sf;
  sf.scene.drag_force = 0.05;  // the intruder is dragged through the bed and turns
  Engine a(sf.scene), b(sf.scene);
  a.step(6000);
  b.step(3000);
  ASSERT_NE(b.intruder().angle, 0.0);
  const std::string path = tmpPath("gd_ckpt_angle.bin");
  saveCheckpoint(b, dumpSceneYaml(sf), path);
  Restored r = loadCheckpoint(path);
  EXPECT_TRUE(sameBits(r.engine->intruder().angle, b.intruder().angle))
      << r.engine->intruder().angle << " vs " << b.intruder().angle;
  EXPECT_EQ(r.engine->stateHash(), b.stateHash());
  r.engine->step(3000);
  EXPECT_TRUE(sameBits(r.engine->intruder().angle, a.intruder().angle))
      << r.engine->intruder().angle << " vs " << a.intruder().angle;
  EXPECT_EQ(r.engine->stateHash(), a.stateHash());
  std::remove(path.c_str());
}

// A version 01 checkpoint (written before the angle was saved: the same
// bytes without the trailing angle) still loads; it resumes with the angle 0
// and the same state otherwise.
TEST(Checkpoint, Version01FileResumesWithAngleZero) {
  SceneFile sf;
  sf.scene.drag_force = 0.05;
  Engine a(sf.scene), b(sf.scene);
  a.step(4000);
  b.step(2000);
  ASSERT_NE(b.intruder().angle, 0.0);
  const std::string path = tmpPath("gd_ckpt_v01.bin");
  saveCheckpoint(b, dumpSceneYaml(sf), path);
  std::string bytes = readBytes(path);
  ASSERT_EQ(bytes.substr(0, 8), "GDCKPT02");
  std::string v1 = bytes.substr(0, bytes.size() - 8 - sizeof(double));  // no angle, no checksum
  v1[7] = '1';
  const uint64_t sum = fnv(v1);
  v1.append(reinterpret_cast<const char*>(&sum), sizeof sum);
  writeBytes(path, v1);
  Restored r = loadCheckpoint(path);
  EXPECT_EQ(r.engine->intruder().angle, 0.0);
  EXPECT_EQ(r.engine->stateHash(), b.stateHash());
  EXPECT_DOUBLE_EQ(r.engine->time(), b.time());
  r.engine->step(2000);
  EXPECT_EQ(r.engine->stateHash(), a.stateHash());
  EXPECT_NEAR(r.engine->intruder().angle, a.intruder().angle - b.intruder().angle,
              1e-12 + 1e-9 * std::fabs(a.intruder().angle));
  std::remove(path.c_str());
}

TEST(Checkpoint, DamagedFilesAreRefusedWithAReason) {
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  const std::string path = tmpPath("gd_ckpt3.bin");
  saveCheckpoint(a, dumpSceneYaml(sf), path);
  std::string bytes;
  {
    std::ifstream f(path, std::ios::binary);
    bytes.assign(std::istreambuf_iterator<char>(f), std::istreambuf_iterator<char>());
  }
  auto expectError = [&](const std::string& content, const char* what) {
    {
      std::ofstream f(path, std::ios::binary | std::ios::trunc);
      f << content;
    }
    try {
      loadCheckpoint(path);
      ADD_FAILURE() << "accepted: " << what;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  };
  expectError(bytes.substr(0, bytes.size() / 2), "checksum");
  std::string flipped = bytes;
  flipped[bytes.size() / 3] ^= 0x40;
  expectError(flipped, "checksum");
  expectError("hello world, not a checkpoint", "not a granular_drag checkpoint");
  std::string v2 = bytes;
  v2[7] = '9';
  expectError(v2, "version");
  EXPECT_THROW(loadCheckpoint("/nonexistent/ckpt"), CheckpointError);
  std::remove(path.c_str());
}

// A file whose checksum is right but whose step count is not what its time
// says: 2^64 - 1 made the scheduler's first stop loop forever (a crafted
// file, found by an audit); any count off its time is refused too.
TEST(Checkpoint, AStepCountOffItsTimeIsRefused) {
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  a.step(10);
  const std::string path = tmpPath("gd_ckpt_step.bin");
  saveCheckpoint(a, dumpSceneYaml(sf), path);
  const std::string bytes = readBytes(path);
  // the state's time and step, written one after the other
  const double t = a.time();
  const uint64_t step = a.stepCount();
  std::string key(reinterpret_cast<const char*>(&t), sizeof t);
  key.append(reinterpret_cast<const char*>(&step), sizeof step);
  const size_t at = bytes.find(key);
  ASSERT_NE(at, std::string::npos);
  auto withStep = [&](uint64_t k) {
    std::string b = bytes.substr(0, bytes.size() - 8);
    std::memcpy(&b[at + sizeof t], &k, sizeof k);
    const uint64_t sum = fnv(b);
    b.append(reinterpret_cast<const char*>(&sum), sizeof sum);
    writeBytes(path, b);
  };
  auto refusal = [&]() -> std::string {
    try {
      loadCheckpoint(path);
    } catch (const CheckpointError& e) {
      return e.what();
    }
    return "accepted";
  };
  withStep(~uint64_t{0});
  EXPECT_NE(refusal().find("step = 18446744073709551615 is above 2^53"), std::string::npos) << refusal();
  withStep(5);
  EXPECT_NE(refusal().find("is not its 5 steps of dt"), std::string::npos) << refusal();
  withStep(step);  // the file as written: loads
  EXPECT_EQ(loadCheckpoint(path).engine->stepCount(), step);
  std::remove(path.c_str());
}

// Loading is a long phase for a large bed: its hook hears the three passes
// in order, each to its end, every kReadChunkBytes at least, and a false
// from it in any pass cancels the load (CheckpointCancelled, not an error).
TEST(Checkpoint, LoadingReportsItsPassesAndCanBeCancelledInEach) {
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  const std::string path = tmpPath("gd_ckpt_progress.bin");
  saveCheckpoint(a, dumpSceneYaml(sf), path);
  const uint64_t size = readBytes(path).size();
  std::vector<std::string> passes;
  std::vector<std::pair<uint64_t, uint64_t>> ends;
  Restored r = loadCheckpoint(path, [&](const char* pass, uint64_t done, uint64_t total) {
    if (passes.empty() || passes.back() != pass) {
      passes.push_back(pass);
      ends.emplace_back();
    }
    EXPECT_LE(done, total);
    EXPECT_GE(done, ends.back().first) << pass;
    ends.back() = {done, total};
    return true;
  });
  EXPECT_EQ(r.engine->stateHash(), a.stateHash());
  EXPECT_EQ(passes, (std::vector<std::string>{"reading", "checking", "restoring"}));
  ASSERT_EQ(ends.size(), 3u);
  EXPECT_EQ(ends[0], std::make_pair(size, size));
  EXPECT_EQ(ends[1], std::make_pair(size - 8, size - 8));
  EXPECT_EQ(ends[2], std::make_pair(size - 8, size - 8));
  for (const char* stop_in : {"reading", "checking", "restoring"}) {
    EXPECT_THROW(loadCheckpoint(path, [&](const char* pass, uint64_t,
                                          uint64_t) { return std::string(pass) != stop_in; }),
                 CheckpointCancelled)
        << stop_in;
  }
  // A file of 2.5 chunks (the real header, then zeros: its checksum fails at
  // the end): the reading and the checking are each heard every chunk.
  std::string big = readBytes(path);
  big.resize(kReadChunkBytes * 5 / 2);
  writeBytes(path, big);
  std::vector<uint64_t> reading, checking;
  EXPECT_THROW(loadCheckpoint(path,
                              [&](const char* pass, uint64_t done, uint64_t) {
                                (std::string(pass) == "reading" ? reading : checking).push_back(done);
                                return true;
                              }),
               CheckpointError);
  EXPECT_EQ(reading, (std::vector<uint64_t>{kReadChunkBytes, 2 * kReadChunkBytes, big.size()}));
  EXPECT_EQ(checking, (std::vector<uint64_t>{kReadChunkBytes, 2 * kReadChunkBytes, big.size() - 8}));
  std::remove(path.c_str());
}

// A checkpoint needs its size twice in memory (the file, the state restored
// from it): one above what the machine has available is refused before a
// byte is allocated or read (a sparse file: no disk or memory used here).
TEST(Checkpoint, LargerThanTheMemoryAvailableIsRefusedAtOnce) {
  const double avail = memAvailableBytes();
  ASSERT_GT(avail, 0) << "/proc/meminfo";
  const double size = avail / 2 + (1ull << 30);
  if (size > static_cast<double>(kMaxCheckpointBytes)) GTEST_SKIP() << "more memory than the size limit";
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  const std::string path = tmpPath("gd_ckpt_huge.bin");
  saveCheckpoint(a, dumpSceneYaml(sf), path);
  ASSERT_EQ(::truncate(path.c_str(), static_cast<off_t>(size)), 0);
  int calls = 0;
  try {
    loadCheckpoint(path, [&](const char*, uint64_t, uint64_t) { return ++calls > 0; });
    ADD_FAILURE() << "accepted";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("of memory: more than the"), std::string::npos) << e.what();
  }
  EXPECT_EQ(calls, 0);  // refused before the first chunk
  std::remove(path.c_str());
}

// saveCheckpoint writes path.tmp and renames it over path: a FIFO or device
// there would be replaced by a regular file (as root, /dev/null).  It is
// refused, named, and left as it was; so is a folder.
TEST(Checkpoint, SavingOverAFifoOrFolderIsRefusedAndLeavesItAlone) {
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  const std::string fifo = tmpPath("gd_ckpt_fifo");
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  for (const std::string& path : {fifo, std::string(::testing::TempDir())}) {
    try {
      saveCheckpoint(a, dumpSceneYaml(sf), path);
      ADD_FAILURE() << "saved over " << path;
    } catch (const CheckpointError& e) {
      EXPECT_NE(std::string(e.what()).find("checkpoint '" + path + "'"), std::string::npos) << e.what();
    }
  }
  struct stat st {};
  ASSERT_EQ(stat(fifo.c_str(), &st), 0);
  EXPECT_TRUE(S_ISFIFO(st.st_mode)) << "the FIFO was replaced";
  struct stat tmp {};
  EXPECT_NE(stat((fifo + ".tmp").c_str(), &tmp), 0) << "a .tmp was left";
  std::remove(fifo.c_str());
}

// A checkpoint replaces only an earlier checkpoint or an empty file: the
// node's save_checkpoint had written over the bag being recorded (its
// .active), the scene file and, through /dev/stdout, its own log.  Another
// program's file is refused, named with what it begins with, and left as
// it was.
TEST(Checkpoint, SavingOverAnotherProgramsFileIsRefusedAndLeavesItAlone) {
  const SceneFile sf = smallBed();
  Engine a(sf.scene);
  const std::string bag = tmpPath("gd_ckpt_over.bag.active");
  const std::string text = "#ROSBAG V2.0\nsome recording";
  {
    std::FILE* f = std::fopen(bag.c_str(), "wb");
    ASSERT_TRUE(f);
    std::fputs(text.c_str(), f);
    std::fclose(f);
  }
  try {
    saveCheckpoint(a, dumpSceneYaml(sf), bag);
    ADD_FAILURE() << "saved over the bag";
  } catch (const CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint '" + bag +
                                         "' exists and is not a checkpoint (it begins "
                                         "'#ROSBAG '"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(readBytes(bag), text);
  // an empty file and an earlier checkpoint are replaced
  const std::string ck = tmpPath("gd_ckpt_over.ckpt");
  std::fclose(std::fopen(ck.c_str(), "wb"));
  saveCheckpoint(a, dumpSceneYaml(sf), ck);
  a.step();
  saveCheckpoint(a, dumpSceneYaml(sf), ck);
  EXPECT_EQ(loadCheckpoint(ck).engine->stepCount(), a.stepCount());
  std::remove(bag.c_str());
  std::remove(ck.c_str());
}
