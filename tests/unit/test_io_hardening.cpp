// Hostile inputs (issue 13): files that are not regular, too large, YAML
// alias bombs, duplicate keys, and checkpoints edited with their checksum
// recomputed are refused with a message naming what is wrong.
#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>

#include "granular_drag/core/hash.h"
#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/file_checks.h"
#include "granular_drag/io/packing_file.h"
#include "granular_drag/io/scene_file.h"
#include "granular_drag/io/summary.h"

using namespace granular_drag;

namespace {
std::string tmpPath(const char* name) { return std::string(::testing::TempDir()) + name; }

template <class E>
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  }
  return "(accepted)";
}

void writeFile(const std::string& path, const std::string& bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f << bytes;
}

std::string readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
}

// the checksum of an edited checkpoint, recomputed as an attacker would
void resum(std::string& b) {
  const uint64_t s = fnv1a(b.data(), b.size() - 8);
  std::memcpy(&b[b.size() - 8], &s, 8);
}
}  // namespace

TEST(InputFiles, DirectoryDevZeroFifoAndSizeAreRefused) {
  EXPECT_NE(errorOf<SceneError>([] { loadSceneFile("/tmp"); }).find("a directory"), std::string::npos);
  EXPECT_NE(errorOf<CheckpointError>([] { loadCheckpoint("/tmp"); }).find("a directory"), std::string::npos);
  EXPECT_NE(errorOf<CheckpointError>([] { loadCheckpoint("/dev/zero"); }).find("character device"),
            std::string::npos);
  const std::string fifo = tmpPath("gd_fifo");
  std::remove(fifo.c_str());
  ASSERT_EQ(mkfifo(fifo.c_str(), 0600), 0);
  // would block in open() without O_NONBLOCK (no writer)
  EXPECT_NE(errorOf<CheckpointError>([&] { loadCheckpoint(fifo); }).find("a FIFO"), std::string::npos);
  EXPECT_NE(errorOf<SceneError>([&] { loadSceneFile(fifo); }).find("a FIFO"), std::string::npos);
  std::remove(fifo.c_str());
  const std::string big = tmpPath("gd_big.yaml");
  {
    std::ofstream f(big);
    f.seekp(static_cast<std::streamoff>(kMaxYamlBytes));  // sparse: no disk used
    f << "\n";
  }
  EXPECT_NE(errorOf<SceneError>([&] { loadSceneFile(big); }).find("larger than the limit"),
            std::string::npos);
  std::remove(big.c_str());
}

TEST(InputFiles, YamlBombsAndDuplicatesAreRefused) {
  // the 370-byte "billion laughs": 9 levels of 9 aliases
  std::string bomb = "a: &a [\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\",\"lol\"]\n";
  for (char c = 'b'; c <= 'i'; ++c) {
    const char p = c - 1;
    bomb += std::string(1, c) + ": &" + c + " [";
    for (int k = 0; k < 9; ++k) bomb += std::string(k ? "," : "") + "*" + p;
    bomb += "]\n";
  }
  EXPECT_NE(errorOf<SceneError>([&] { parseSceneYaml(bomb); }).find("aliases"), std::string::npos);
  std::string deep = "a: ";
  for (int k = 0; k < 100; ++k) deep += "[";
  EXPECT_NE(errorOf<SceneError>([&] { parseSceneYaml(deep); }).find("nesting"), std::string::npos);
  std::string wide;
  for (int k = 0; k < 20000; ++k) wide += "k" + std::to_string(k) + ": 1\n";
  EXPECT_NE(errorOf<SceneError>([&] { parseSceneYaml(wide); }).find("YAML nodes"), std::string::npos);
  EXPECT_NE(errorOf<SceneError>([] { parseSceneYaml("phi: 0.8\nphi: 0.7\n"); }).find("duplicate key 'phi'"),
            std::string::npos);
  EXPECT_NE(errorOf<SceneError>([] {
              parseSceneYaml("grains:\n  n: 5\n  n: 6\n");
            }).find("duplicate key 'grains.n'"),
            std::string::npos);
  EXPECT_NE(
      errorOf<SceneError>([] { parseSceneYaml("phi: 0.8\n---\nphi: 0.7\n"); }).find("one YAML document"),
      std::string::npos);
  // a scene as written by dumpSceneYaml passes
  EXPECT_NO_THROW(parseSceneYaml(dumpSceneYaml(SceneFile{})));
}

TEST(OutputFiles, CheckedBeforeTheRun) {
  EXPECT_NE(errorOf<FileError>([] { checkOutputPath("/tmp", "summary"); }).find("a directory"),
            std::string::npos);
  EXPECT_NE(errorOf<FileError>([] { checkOutputPath("/tmp/", "summary"); }).find("directory"),
            std::string::npos);
  EXPECT_NE(
      errorOf<FileError>([] { checkOutputPath("/nonexistent/x.json", "summary"); }).find("does not exist"),
      std::string::npos);
  // /proc is writable to root by access(2) but takes no new file (a probe file finds it out)
  EXPECT_EQ(errorOf<FileError>([] {
              checkOutputPath("/proc/x.json", "summary");
            }).rfind("summary '/proc/x.json' cannot be written: no file can be created in '/proc' (", 0),
            0u);
  EXPECT_NE(errorOf<FileError>([] { checkOutputPath("/dev/null", "bag"); }).find("not a regular file"),
            std::string::npos);
  EXPECT_NO_THROW(checkOutputPath(tmpPath("gd_out.json"), "summary"));
}

// The file an output is written to first (PATH.tmp, a bag's PATH.active):
// a FIFO there blocked the open forever after the whole run (a folder
// failed only then), so it is refused up front, and the open itself never
// blocks nor writes into anything but a regular file.
TEST(OutputFiles, TheStagingFileIsCheckedAndNeverBlocks) {
  const std::string out = tmpPath("gd_staged.json"), tmp = out + ".tmp";
  std::remove(tmp.c_str());
  ASSERT_EQ(::mkfifo(tmp.c_str(), 0600), 0);
  EXPECT_NE(errorOf<FileError>([&] {
              checkOutputPath(out, "summary");
            }).find("'" + tmp + "', where it is written first, exists and is a FIFO"),
            std::string::npos);
  EXPECT_NE(errorOf<FileError>([&] { checkOutputPath(out, "bag", ".tmp"); }).find("a FIFO"),
            std::string::npos);
  EXPECT_NO_THROW(checkOutputPath(out, "bag", ".active"));  // another staging name: not this one's
  EXPECT_NE(errorOf<FileError>([&] { std::fclose(openTempFile(tmp, "summary")); }).find("is a FIFO"),
            std::string::npos);
  std::remove(tmp.c_str());
  ASSERT_EQ(::mkdir(tmp.c_str(), 0700), 0);
  EXPECT_NE(errorOf<FileError>([&] { checkOutputPath(out, "summary"); }).find("is a directory"),
            std::string::npos);
  EXPECT_NE(
      errorOf<FileError>([&] { std::fclose(openTempFile(tmp, "summary")); }).find("cannot write summary"),
      std::string::npos);
  ::rmdir(tmp.c_str());
  {  // a regular file left by a killed run is emptied and reused
    std::ofstream(tmp) << "stale stale stale";
    std::FILE* f = openTempFile(tmp, "summary");
    std::fputs("new", f);
    std::fclose(f);
    std::ifstream in(tmp);
    std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    EXPECT_EQ(text, "new");
  }
  std::remove(tmp.c_str());
}

// A link left or planted where a file is written first (PATH.tmp, a bag's
// PATH.active) is removed, not followed: the file it leads to stays as it
// was (it was overwritten, or emptied through a hard link).  A staging name
// that is too long, and a file system without room for what the caller says
// the file needs, are found before any work.
TEST(OutputFiles, LinksAtTheStagingNameAreRemovedNotFollowed) {
  const std::string victim = tmpPath("gd_victim.txt"), tmp = tmpPath("gd_linked.json.tmp");
  auto text = [](const std::string& path) {
    std::ifstream in(path);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  for (const bool hard : {false, true}) {
    std::ofstream(victim) << "precious";
    std::remove(tmp.c_str());
    ASSERT_EQ(hard ? ::link(victim.c_str(), tmp.c_str()) : ::symlink(victim.c_str(), tmp.c_str()), 0);
    std::FILE* f = openTempFile(tmp, "summary");
    std::fputs("new", f);
    std::fclose(f);
    EXPECT_EQ(text(victim), "precious") << (hard ? "hard link" : "symbolic link");
    EXPECT_EQ(text(tmp), "new");
    struct stat st;
    ASSERT_EQ(::lstat(tmp.c_str(), &st), 0);
    EXPECT_TRUE(S_ISREG(st.st_mode));
    EXPECT_EQ(st.st_nlink, 1u);
    const int fd = openOutputFd(tmp, "bag");  // a regular file of its own: emptied and reused
    ::close(fd);
    EXPECT_EQ(text(tmp), "");
  }
  std::remove(tmp.c_str());
  std::remove(victim.c_str());
  // a name that fits, whose staging name does not (NAME_MAX 255)
  const std::string dir = ::testing::TempDir(), longest = dir + std::string(253, 'a');
  EXPECT_NE(
      errorOf<FileError>([&] { checkOutputPath(longest, "checkpoint"); }).find("where it is written first"),
      std::string::npos);
  EXPECT_NE(errorOf<FileError>([&] { checkOutputPath(longest, "bag", ".active"); }).find("too long"),
            std::string::npos);
  EXPECT_NO_THROW(checkOutputPath(dir + std::string(251, 'a'), "checkpoint"));
  // room: what the caller needs, not the 1 MiB minimum, when it says so
  EXPECT_NE(errorOf<FileError>([&] {
              checkOutputPath(tmpPath("gd_room.ck"), "checkpoint", ".tmp", uint64_t{1} << 62);
            }).find("KiB it needs"),
            std::string::npos);
}

// Two names of one file: the tool refuses an output that is its input or
// another output (the second writer destroyed the first's file).
TEST(OutputFiles, SameFileSeesThroughNamesAndLinks) {
  const std::string a = tmpPath("gd_same_a.txt"), link = tmpPath("gd_same_link.txt");
  std::ofstream(a) << "x";
  std::remove(link.c_str());
  ASSERT_EQ(::symlink(a.c_str(), link.c_str()), 0);
  EXPECT_TRUE(sameFile(a, link));
  EXPECT_TRUE(sameFile(a, tmpPath("./gd_same_a.txt")));
  EXPECT_FALSE(sameFile(a, tmpPath("gd_same_b.txt")));
  const std::string n1 = tmpPath("gd_none/../gd_none.txt"), n2 = tmpPath("gd_none.txt");  // neither exists
  EXPECT_TRUE(sameFile(n1, n2));
  std::remove(link.c_str());
  std::remove(a.c_str());
}

// --write-packing's file: whole under its name or not there at all; a stop
// request is heard every kPackingPollLines lines (a bed of 2e7 grains is
// ~10 s of writing).
TEST(OutputFiles, PackingFileIsWholeOrAbsentAndStopsWhenAsked) {
  State s;
  const int n = 2 * kPackingPollLines + 100;
  s.n_grains = n - 1;
  s.Lx = s.Ly = 1000;
  for (auto* v : {&s.x, &s.y, &s.radius, &s.mass}) v->assign(n, 0.5);
  s.species.assign(n, 0);
  const std::string path = tmpPath("gd_packing.txt");
  std::remove(path.c_str());
  int polls = 0;
  writePackingFile(s, 0.04, path, [&] { return ++polls < 0; });
  EXPECT_EQ(polls, 3);  // lines 0, 16384, 32768
  const std::string text = readFile(path);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), n + 2);  // the header's two lines, one a particle
  EXPECT_EQ(text.rfind("# granular_drag packing: Lx 1000 Ly 1000 n_grains 32867 n_walls 0 dt 0.04", 0), 0u);
  polls = 0;
  EXPECT_NE(errorOf<PackingFileCancelled>(
                [&] { writePackingFile(s, 0.04, path + "2", [&] { return ++polls == 2; }); }),
            "(accepted)");
  EXPECT_EQ(polls, 2);  // stopped at line 16384
  struct stat st;
  EXPECT_NE(::stat((path + "2").c_str(), &st), 0);      // nothing under the name
  EXPECT_NE(::stat((path + "2.tmp").c_str(), &st), 0);  // nor its temporary file
  EXPECT_NE(::stat((path + ".tmp").c_str(), &st), 0);
  std::remove(path.c_str());
}

TEST(Summary, NonUtf8BytesKeepTheJsonValid) {
  EXPECT_EQ(jsonEscape("a\xff"
                       "b"),
            "\"a\\\\xffb\"");
  EXPECT_EQ(jsonEscape("\xc3\xa9"), "\"\xc3\xa9\"");                   // valid UTF-8 kept
  EXPECT_EQ(jsonEscape("\xc3"), "\"\\\\xc3\"");                        // truncated sequence
  EXPECT_EQ(jsonEscape("\xed\xa0\x80"), "\"\\\\xed\\\\xa0\\\\x80\"");  // a surrogate
}

class EditedCheckpoint : public ::testing::Test {
 protected:
  void SetUp() override {
    SceneFile sf;
    sf.scene.grains.n = 300;
    sf.scene.intruder.diameter = 4;
    sf.scene.drag_force = 0.05;
    yaml = dumpSceneYaml(sf);
    Engine e(sf.scene);
    e.step(200);
    path = tmpPath("gd_edit.ckpt");
    saveCheckpoint(e, yaml, path);
    bytes = readFile(path);
    // layout (checkpoint.cpp): magic 8, yaml (u64 + text), n_grains i32,
    // n_walls i32, Lx, Ly, time, step, image, then x (u64 + n doubles), y ...
    state = 8 + 8 + yaml.size();
    n = 1 + 300 + 0;
    int32_t nw;
    std::memcpy(&nw, &bytes[state + 4], 4);
    n += nw;
  }
  void TearDown() override { std::remove(path.c_str()); }
  std::string refusal(std::string b) {
    resum(b);
    writeFile(path, b);
    return errorOf<CheckpointError>([&] { loadCheckpoint(path); });
  }
  void putDouble(std::string& b, size_t at, double v) { std::memcpy(&b[at], &v, 8); }
  size_t lxAt() const { return state + 8; }
  size_t timeAt() const { return state + 24; }
  size_t xAt(int i) const { return state + 48 + 8 + 8 * i; }
  size_t yAt(int i) const { return xAt(0) + 8 * n + 8 + 8 * i; }
  std::string yaml, path, bytes;
  size_t state = 0, n = 0;
};

TEST_F(EditedCheckpoint, UneditedLoads) { EXPECT_EQ(refusal(bytes), "(accepted)"); }

TEST_F(EditedCheckpoint, NanTime) {
  std::string b = bytes;
  putDouble(b, timeAt(), NAN);
  EXPECT_NE(refusal(b).find("time = nan is not finite"), std::string::npos) << refusal(b);
}

TEST_F(EditedCheckpoint, ZeroBox) {
  std::string b = bytes;
  putDouble(b, lxAt(), 0.0);
  EXPECT_NE(refusal(b).find("box 0 x"), std::string::npos) << refusal(b);
}

TEST_F(EditedCheckpoint, ParticleFarOutside) {
  std::string b = bytes;
  putDouble(b, xAt(5), 1e300);
  EXPECT_NE(refusal(b).find("particle 5 at (1.0000000000000001e+300"), std::string::npos) << refusal(b);
  b = bytes;
  putDouble(b, yAt(7), -1e3);
  EXPECT_NE(refusal(b).find("particle 7"), std::string::npos) << refusal(b);
  b = bytes;
  putDouble(b, xAt(3), INFINITY);
  EXPECT_NE(refusal(b).find("x[3] = inf is not finite"), std::string::npos) << refusal(b);
}

TEST_F(EditedCheckpoint, EditedEmbeddedScene) {
  // same length, so the layout stays: an out-of-range value, then a valid one
  // that no longer matches the saved box
  const size_t at = bytes.find("phi: 0.8");
  ASSERT_NE(at, std::string::npos);
  std::string b = bytes;
  b.replace(at, 8, "phi: 0.9");
  EXPECT_NE(refusal(b).find("phi = 0.9"), std::string::npos) << refusal(b);
  b = bytes;
  b.replace(at, 8, "phi: 0.7");
  EXPECT_NE(refusal(b).find("is not its scene's"), std::string::npos) << refusal(b);
}

TEST_F(EditedCheckpoint, CutShortOrFlippedIsNamedAsSuch) {
  // not re-summed: what a copy cut short or a flipped bit leaves
  writeFile(path, bytes.substr(0, bytes.size() / 2));
  const std::string cut = errorOf<CheckpointError>([&] { loadCheckpoint(path); });
  EXPECT_NE(cut.find("corrupt or truncated"), std::string::npos) << cut;
  EXPECT_NE(cut.find(std::to_string(bytes.size() / 2) + " bytes"), std::string::npos) << cut;
  std::string b = bytes;
  b[b.size() / 2] ^= 0x10;
  writeFile(path, b);
  const std::string flipped = errorOf<CheckpointError>([&] { loadCheckpoint(path); });
  EXPECT_NE(flipped.find("corrupt or truncated"), std::string::npos) << flipped;
}

// The neighbour list (after the 15 double arrays and the species bytes):
// a NaN tangential stretch and a particle paired with itself were accepted
// (the first poisons every later force, the second reads as an overlap of
// a whole diameter "between particles 0 and 0").
TEST_F(EditedCheckpoint, NeighbourListEdits) {
  const size_t start_at = xAt(0) - 8 + 15 * (8 + 8 * n) + 8 + n;  // start: u64 + (n + 1) int32
  const size_t nbr_at = start_at + 8 + 4 * (n + 1);               // nbr: u64 + np int32
  uint64_t np;
  std::memcpy(&np, &bytes[nbr_at], 8);
  ASSERT_GT(np, 0u);
  ASSERT_LT(nbr_at + 8 + 4 * np + 8 + 8 * np, bytes.size());
  const size_t hist_at = nbr_at + 8 + 4 * np + 8;  // history: u64 + np doubles
  std::string b = bytes;
  putDouble(b, hist_at + 8 * (np / 2), NAN);
  EXPECT_NE(refusal(b).find("a tangential stretch"), std::string::npos) << refusal(b);
  // the first pair of the first row with a neighbour, made a self-pair
  int32_t row = 0, k0 = 0, k1 = 0;
  for (; row < static_cast<int32_t>(n); ++row) {
    std::memcpy(&k0, &bytes[start_at + 8 + 4 * row], 4);
    std::memcpy(&k1, &bytes[start_at + 8 + 4 * (row + 1)], 4);
    if (k1 > k0) break;
  }
  ASSERT_LT(row, static_cast<int32_t>(n));
  b = bytes;
  std::memcpy(&b[nbr_at + 8 + 4 * k0], &row, 4);
  EXPECT_NE(refusal(b).find("listed as its own neighbour"), std::string::npos) << refusal(b);
  // a lower index (the first row past the intruder's with a neighbour): the
  // pair would be counted from the other row too
  for (row = 1; row < static_cast<int32_t>(n); ++row) {
    std::memcpy(&k0, &bytes[start_at + 8 + 4 * row], 4);
    std::memcpy(&k1, &bytes[start_at + 8 + 4 * (row + 1)], 4);
    if (k1 > k0) break;
  }
  ASSERT_LT(row, static_cast<int32_t>(n));
  b = bytes;
  const int32_t lower = row - 1;
  std::memcpy(&b[nbr_at + 8 + 4 * k0], &lower, 4);
  EXPECT_NE(refusal(b).find("a row holds only higher indices"), std::string::npos) << refusal(b);
  // the same neighbour twice in a row (its force applied twice): the first
  // row with two neighbours, its second entry set to its first
  for (row = 0; row < static_cast<int32_t>(n); ++row) {
    std::memcpy(&k0, &bytes[start_at + 8 + 4 * row], 4);
    std::memcpy(&k1, &bytes[start_at + 8 + 4 * (row + 1)], 4);
    if (k1 > k0 + 1) break;
  }
  ASSERT_LT(row, static_cast<int32_t>(n));
  b = bytes;
  std::memcpy(&b[nbr_at + 8 + 4 * (k0 + 1)], &b[nbr_at + 8 + 4 * k0], 4);
  EXPECT_NE(refusal(b).find("twice or out of order"), std::string::npos) << refusal(b);
}

TEST_F(EditedCheckpoint, CountsBeyondTheFile) {
  std::string b = bytes;
  const uint64_t huge = 1ull << 40;
  std::memcpy(&b[xAt(0) - 8], &huge, 8);  // x's length
  EXPECT_NE(refusal(b).find("corrupt"), std::string::npos) << refusal(b);
}
