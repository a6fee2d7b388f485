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
// kMinFreeBytes free (or the bytes the caller says the file needs).
#pragma once

#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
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

// A long read's hook: bytes read so far and the file's size, called after
// every kReadChunkBytes (tens of ms at most) and at the end; it stops the
// read by throwing (the file is closed, the buffer freed, the exception
// reaches the caller).
using ReadProgress = std::function<void(uint64_t done, uint64_t total)>;
constexpr uint64_t kReadChunkBytes = 16ull << 20;

// The end of a write through a temporary file beside the target (tmp, then
// renamed over path): f is flushed, fsynced and closed, then renamed, so
// path holds either the whole new file or what it held before.  write_errno:
// the errno of an earlier failed write into f, 0 when every write went
// through.  On any failure tmp is removed and FileError names `what`, the
// file and the reason.  discardTempFile closes and removes it (a stopped
// write).
void finishTempFile(std::FILE* f, const std::string& tmp, const std::string& path, const char* what,
                    int write_errno);
void discardTempFile(std::FILE* f, const std::string& tmp);

// The whole file as bytes; throws FileError naming `what`, the path and the
// reason (missing, unreadable, a directory, a FIFO or device, too large).
// readInputBytes holds them in one buffer of the file's size, read in
// chunks and never zero-filled first (a large checkpoint); readInputFile
// returns them as a string (a scene file).
struct FileBytes {
  std::unique_ptr<char[]> data;
  size_t size = 0;
};
// memory_per_byte: the memory the caller needs per byte of the file (a
// checkpoint: 2, the file and the state restored from it); a file whose
// need is above MemAvailable is refused before any allocation, naming both.
FileBytes readInputBytes(const std::string& path, const char* what, uint64_t max_bytes,
                         const ReadProgress& progress = nullptr, double memory_per_byte = 1.0);

// /proc/meminfo's MemAvailable [bytes]; NaN where it cannot be read.
double memAvailableBytes();
std::string readInputFile(const std::string& path, const char* what, uint64_t max_bytes);

// Throws FileError naming `what`, the path and the reason.  staging: the
// suffix of the file written first and renamed (or moved) over path
// (".tmp", a bag's ".active"): if one is there and is no regular file (a
// folder, a FIFO that would block the open), that is refused too, before
// any work.
void checkOutputPath(const std::string& path, const char* what, const char* staging = ".tmp",
                     uint64_t need_bytes = kMinFreeBytes);

// Opens path for writing (a file descriptor), created or emptied: without
// blocking on a FIFO, never through a symbolic link, and only if it is (or
// becomes) a regular file with no other name: a symbolic or hard link found
// there is removed first (its target is left alone), so what is written or
// emptied is never a file outside the outputs, even one linked there while
// the run went on.  Throws FileError "cannot write NAME: why", NAME being
// `what` and the path.
int openOutputFd(const std::string& path, const std::string& what);
// The same, as a stdio stream (the staging file PATH.tmp of an atomic write).
std::FILE* openTempFile(const std::string& tmp, const char* what);

// An output path that is a symbolic link, resolved to the file it leads to
// (other paths unchanged).  Outputs are written through a temporary file
// renamed over the path: renamed over the link, that would replace the link
// with a file and leave its target as it was.  Throws FileError naming
// `what` for a link that leads to no file.
std::string resolveOutputLink(const std::string& path, const char* what);

// Two names of one file (the same inode, or the same absolute path with
// symbolic links resolved as far as they exist).
bool sameFile(const std::string& a, const std::string& b);

// path as an absolute path: a relative one is taken from the current
// directory (a reply naming a file must not depend on the reader's cwd).
// Unchanged where the cwd cannot be read.
std::string absolutePath(const std::string& path);

}  // namespace granular_drag
