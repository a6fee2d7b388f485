// Checkpoint and restart: the full engine state in one file, so a run can be
// stopped and resumed and continue bit-identically to one that never stopped
// (tested by state hash).
//
// What is saved: the scene (as the YAML the run was started from, so a
// resumed run is validated like a new one), every per-particle array (the
// forces too: the first half kick of the next step uses them), time, step,
// the intruder's image count, the neighbour list as it stands (rows,
// tangential history, the positions of its last build, so the next rebuild
// falls on the same step), the per-pair force buffers of the threaded and
// sleeping kernels, the sleep state, the drive (mode, command, external
// forces), the energy ledger, the largest overlap seen, the load-cell
// reading and the intruder's integrated rotation angle.  No random numbers
// are drawn after packing, so there is no RNG state.
//
// Format: "GDCKPT" + version, then little-endian fields; the reader checks
// magic, version, sizes and a trailing checksum and names what is wrong.
// Version 02 is written; 01 (no rotation angle) is still read, and resumes
// with the angle 0.
//
// Loading a large bed is a long phase (~180 B a particle: 3.6 GB and tens
// of seconds at 2e7 grains), so it reports progress and can be cancelled
// between chunks of 16 MiB (kReadChunkBytes) in each of its three passes: reading the file,
// checking its checksum, restoring the arrays.  It holds the file once in
// memory (no copies of it) besides the engine it builds.
#pragma once

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "granular_drag/core/engine.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

struct CheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// A checkpoint's size a particle, about (the arrays, the list and its
// history; measured 176 B on the paper scene): for a caller's estimate.
constexpr double kCheckpointBytesPerParticle = 180;
// The room to ask for a checkpoint of n particles: that estimate and a
// quarter more, the scene text and 64 kB of headers.
inline uint64_t checkpointBytes(size_t n, size_t scene_bytes) {
  return static_cast<uint64_t>(1.25 * kCheckpointBytesPerParticle * static_cast<double>(n)) + scene_bytes +
         (uint64_t{64} << 10);
}

// Writes to path.tmp then renames: a checkpoint is never half written.
// Throws CheckpointError naming the path and why when it is not a place for
// a file (checkOutputPath: a folder, device or FIFO, a missing or read-only
// folder, a full disk); nothing is written then.
void saveCheckpoint(const Engine& e, const std::string& scene_yaml, const std::string& path);

struct Restored {
  std::unique_ptr<Engine> engine;
  std::string scene_yaml;  // as saved
  SceneFile scene;         // scene_yaml parsed and validated (the one parse of it)
};
// The loading's hook: the pass ("reading", "checking", "restoring"), its
// bytes done and its total, at least every 16 MiB of each pass and at its end; returning
// false cancels the load (CheckpointCancelled, nothing restored).
using LoadProgress = std::function<bool(const char* pass, uint64_t done, uint64_t total)>;
struct CheckpointCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};
// Throws CheckpointError (unreadable, wrong format, truncated, corrupt, or a
// saved scene that no longer validates), CheckpointCancelled by the hook.
Restored loadCheckpoint(const std::string& path, const LoadProgress& progress = nullptr);

// Resuming a run: the one policy of the headless tool (--resume, --set) and
// the node (~resume_from, the ~scene parameters).
//   - The engine comes from the checkpoint: physics, state, drive (mode and
//     command), ledger.  Its scene is the checkpoint's, parsed once.
//   - `overrides` ("key=value", the key table's keys) are applied over the
//     checkpoint's scene: run.*, output.* and compute.* keys freely (a
//     thread count is not physics: Engine::setThreads, the same bits); any
//     other key only to the value the checkpoint already has (so a launch
//     file that reloads the run's own scene passes), else SceneError naming
//     the key and both values, "only run.*, output.* and compute.* keys may
//     change".
//   - The result is validated like a new run's scene (SceneError).
// File problems throw CheckpointError.
struct Resumed {
  std::unique_ptr<Engine> engine;
  SceneFile scene;  // the checkpoint's, with the overrides
};
Resumed resumeRun(const std::string& path, const std::vector<std::string>& overrides,
                  const LoadProgress& progress = nullptr);

}  // namespace granular_drag
