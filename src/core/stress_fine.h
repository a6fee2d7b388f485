// The stress grid's window arithmetic and its fast method (a fine grid
// smoothed once per window, StressMethod::kFast): internal to the core,
// shared by observables.cpp (the exact deposit, the reference, and
// StressField), stress_fine.cpp (the fine grid and its smoothing) and
// stress_batch.cpp (the snapshots' terms onto it).  The fast method is
// exact-equivalent because its weights come from the very same
// axisWeights as the exact deposit (observables.h, docs/PERFORMANCE.md,
// "Stress grid").
#pragma once

#include <cstddef>
#include <vector>

#include "granular_drag/core/observables.h"

namespace granular_drag {
namespace stress_detail {

// GCC vector types: 4 doubles (one node's tensor, or one axis's 4 weights)
// and the lane indices of a shuffle.
typedef double V4 __attribute__((vector_size(32), aligned(8)));
typedef long long V4i __attribute__((vector_size(32)));

// The deposit window of one axis: the two nodes that bracket the point and
// rc = ceil(3w/h) more on each side (2 rc + 2 nodes, reaching >= 3w either
// way), rc at most kMaxHalf = 600.  That holds every accepted
// output.kernel_width / output.stress_cell (w <= 20 d, h >= 0.1 d, so
// 3w/h <= 600; key table in src/io/scene_file.cpp), so an accepted deposit
// is never cut; a wider kernel (only possible by building a StressGridSpec
// by hand) is cut to the window, which stays centred on the point, so the
// centroid stays right and only the tails are lost.  Fixed-size stack
// buffers (3 x 1202 entries, 24 KB): nothing is allocated per deposit.
constexpr int kMaxHalf = 600;
constexpr int kMaxSpan = 2 * kMaxHalf + 2;

// The Gaussian exp(-u^2/w^2) of one axis at the window nodes, divided by
// its value at the node nearest p (observables.cpp has the recurrence);
// fills g[0 .. 2rc+1] and returns the index of the window's first node.
int axisWeights(double p, double origin, double h, double inv_w2, double step2, int rc, double* g);

// Fine nodes per cell for spec g (0: use the exact deposit; stress_fine.cpp).
int fineFactor(const StressGridSpec& g);
bool sameSpec(const StressGridSpec& a, const StressGridSpec& b);
// The largest fine grid the fast method builds (else: the exact deposit).
constexpr size_t kMaxFineNodes = size_t{1} << 22;
// Snapshots batched per sweep of the fine grid (flushBatch): at most
// kMaxBatch, and fewer where the batched terms pass kMinBatchBytes, or,
// where the two fine grids outgrow kCachedGridBytes, the grids' own size.
// A flush sweeps the whole grid, and a batch spreads that sweep over its
// snapshots; but the batch is also memory the terms pass through.  A grid
// that stays in the last-level cache is cheap to sweep, so there a small
// batch, which stays in the L2 cache between the append and the flush,
// pays; a grid in DRAM is not, so there the batch grows to the grid's size.
// Measured (user CPU, alternating; docs/PERFORMANCE.md, "Stress grid",
// sixth pass): the paper scene (grids 2.3 MB), on/off over 12 rounds: an
// 8 MB cap (32 snapshots) 1.121, 1 MB (~5 snapshots) 1.108, 256 kB 1.112;
// 2e5 grains (grids 174 MB, 21 MB of terms a snapshot), the stress part of
// 40 snapshots over 3 rounds: a cap of the grids' size (8 snapshots) 0.52 s,
// half of it 0.73 s.
constexpr int kMaxBatch = 32;
constexpr size_t kMinBatchBytes = size_t{1} << 20;
constexpr size_t kCachedGridBytes = size_t{8} << 20;
bool batchFull(const FineStressGrid& f);

// (Re)builds the fine grid for spec g when it or the box changed.
void prepareFine(FineStressGrid& f, const StressGridSpec& g, bool periodic, double lx);
// One snapshot's terms into the batch's buckets.
void depositSnapshot(FineStressGrid& f, const Engine& e, const StressGridSpec& g, double ox, double oy);
// The batched snapshots onto the fine accumulators.
void flushBatch(const FineStressGrid& f, double* cacc, double* kacc);
// One fine accumulator (its used rows `used`) smoothed into four coarse
// arrays, times scale; with consume, its used rows are zeroed (and unmarked)
// once the smoothing is done with them.
void smoothFine(const FineStressGrid& f, const StressGridSpec& g, double* acc, std::vector<char>& used,
                double scale, std::vector<double>* out[4], bool consume);
// Zeroes the used rows of both accumulators (and unmarks them).
void clearFine(const FineStressGrid& f);

}  // namespace stress_detail
}  // namespace granular_drag
