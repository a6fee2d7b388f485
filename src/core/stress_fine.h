// The stress grid's window arithmetic and its fast method (a fine grid
// smoothed once per window, StressMethod::kFast): internal to the core,
// shared by observables.cpp (the exact deposit, the reference, and
// StressField) and stress_fine.cpp (the fine grid).  The fast method is
// exact-equivalent because its weights come from the very same
// axisWeights as the exact deposit (observables.h, docs/PERFORMANCE.md,
// "Stress grid").
#pragma once

#include <cstddef>
#include <vector>

#include "granular_drag/core/observables.h"

namespace granular_drag {
namespace stress_detail {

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
// kMaxBatch, and fewer where the batched terms would pass
// max(kMinBatchBytes, the two fine grids' bytes), so the batch never holds
// more than the grids themselves on a large bed (2e5 grains: ~8 snapshots,
// as before).  Measured at the defaults (perf share of the deposit, paper
// scene): 8 snapshots 5.8 %, 16 5.1 %, 32 4.5 % of the run (the grid's
// lines are fetched once per batch, docs/PERFORMANCE.md, "Stress grid");
// 32 is ~7 MB of terms at 2000 grains.
constexpr int kMaxBatch = 32;
constexpr size_t kMinBatchBytes = size_t{8} << 20;
bool batchFull(const FineStressGrid& f);

// (Re)builds the fine grid for spec g when it or the box changed.
void prepareFine(FineStressGrid& f, const StressGridSpec& g, bool periodic, double lx);
// One snapshot's terms into the batch's buckets.
void depositSnapshot(FineStressGrid& f, const Engine& e, const StressGridSpec& g, double ox, double oy);
// The batched snapshots onto the fine accumulators.
void flushBatch(const FineStressGrid& f, double* cacc, double* kacc);
// One fine accumulator smoothed into four coarse arrays, times scale.
void smoothFine(const FineStressGrid& f, const StressGridSpec& g, const double* acc, double scale,
                std::vector<double>* out[4]);

}  // namespace stress_detail
}  // namespace granular_drag
