// Checks on the files a run reads and writes, done before anything is parsed
// or simulated (issue 13).  No ROS.
//
// Inputs (scene, overrides, checkpoint): readInputFile() opens with
// O_NONBLOCK (a FIFO never blocks open()), requires a regular file, refuses
// one above its size limit before reading a byte of it, and reads at most
// that limit.  Limits: kMaxYamlBytes for scene files, kMaxCheckpointBytes for
// checkpoints (the checkpoint reader then checks the header's counts against
// the file's size before it allocates).
//
// Outputs (bag, summary, checkpoint, packing): checkOutputPath() refuses a
// path that is a directory or another non-regular file, whose directory does
// not exist, is not a directory or cannot take a new file (a probe file is
// created and removed: this also catches read-only mounts and /proc, where
// access() says yes to root), or whose file system has less than
// kMinFreeBytes free.
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>

namespace granular_drag {

struct FileError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

constexpr uint64_t kMaxYamlBytes = 16ull << 20;  // 16 MiB: a scene file is ~2 KiB
constexpr uint64_t kMaxCheckpointBytes = 64ull
                                         << 30;  // 64 GiB: ~1e8 grains; the header's counts bound it further
constexpr uint64_t kMinFreeBytes = 1ull << 20;   // 1 MiB free at least in an output's file system

// The whole file as bytes; throws FileError naming `what`, the path and the
// reason (missing, unreadable, a directory, a FIFO or device, too large).
std::string readInputFile(const std::string& path, const char* what, uint64_t max_bytes);

// Throws FileError naming `what`, the path and the reason.
void checkOutputPath(const std::string& path, const char* what);

}  // namespace granular_drag
