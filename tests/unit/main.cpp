// The gtest main of both unit-test binaries.  Each run gets a private
// scratch folder for ::testing::TempDir() (TEST_TMPDIR, made under TMPDIR or
// /tmp and removed at the end), so that two runs at once -- the sanitized
// and the plain binary, two CI jobs on one machine, tests/mutation/run.py
// beside a build -- never read each other's checkpoints or bags.
#include <ftw.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <string>

namespace {

int removeEntry(const char* path, const struct stat*, int, struct FTW*) { return std::remove(path); }

}  // namespace

int main(int argc, char** argv) {
  ::testing::InitGoogleTest(&argc, argv);
  const char* base = std::getenv("TMPDIR");
  std::string tmpl = std::string(base && *base ? base : "/tmp") + "/gd_unit_XXXXXX";
  const char* dir = ::mkdtemp(tmpl.data());
  if (!dir) {
    std::perror(("cannot make a scratch folder " + tmpl).c_str());
    return 2;
  }
  ::setenv("TEST_TMPDIR", dir, 1);
  const int rc = RUN_ALL_TESTS();
  ::nftw(dir, removeEntry, 16, FTW_DEPTH | FTW_PHYS);
  return rc;
}
