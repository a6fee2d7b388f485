// The stress grid's batch (StressMethod::kFast): each snapshot's terms
// (every contact and every moving grain) appended to buckets by band of
// fine rows, and put on the fine grid (stress_fine.cpp) a batch of
// snapshots at a time with quadratic B-spline weights.  The batch's size
// and why: stress_fine.h; the design, its error and cost: observables.h
// and docs/PERFORMANCE.md ("Stress grid").
#include <algorithm>
#include <cmath>
#include <cstdint>

#include "granular_drag/core/engine.h"
#include "simd_clones.h"
#include "stress_fine.h"

namespace granular_drag {
namespace stress_detail {

// Quadratic B-spline weights of the nodes -1, 0, 1 around the nearest
// node, at e in [-1/2, 1/2):
//   B = ((1/2 - e)^2 / 2, 3/4 - e^2, (1/2 + e)^2 / 2, 0),
// which sum to one (to round-off), as one vector expression (a lane's
// roundings are the same in every clone: no FMA), the
// fourth lane 0.  The smoothing's weights are the matching spline
// coefficients (buildAxis's prefilter).
// (Out through a reference: a V4 returned or passed by value changes the ABI
// where AVX is off, -Werror=psabi.)
__attribute__((always_inline)) inline void splineWeights(double e, V4& B) {
  const V4 E = {e, e, e, e};
  const V4 u = E * (V4){-1.0, 1.0, 1.0, 0.0} + (V4){0.5, 0.0, 0.5, 0.0};  // 1/2 - e, e, 1/2 + e, 0
  B = u * u * (V4){0.5, -1.0, 0.5, 0.0} + (V4){0.0, 0.75, 0.0, 0.0};
}

// Deposits the tensor t at fine-grid coordinates (fx, fy) (in fine nodes,
// margins included, inside the grid's stencil range): 3 x 3 nodes around
// the nearest one, 4 components each, i.e. three rows of 12 contiguous
// doubles.  Written with GCC vector types, which the AVX-512 and AVX2
// clones run as one 256-bit multiply and add a node and the baseline clone
// as two 128-bit ones: the same products By (Bx t) and the same sums.  (Left
// to the auto-vectoriser, the products were formed one double at a time
// and spilled: 35 more instructions a term, callgrind, with the 4 x 4
// stencil this replaced.)
__attribute__((always_inline)) inline void fineDeposit(int nfx, double fx, double fy, const V4& t,
                                                       double* __restrict acc) {
  const int jx = static_cast<int>(fx + 0.5), jy = static_cast<int>(fy + 0.5);  // the nearest node
  V4 Bx, By;
  splineWeights(fx - jx, Bx);
  splineWeights(fy - jy, By);
  // each weight in every lane (a shuffle)
  const V4i k0 = {0, 0, 0, 0}, k1 = {1, 1, 1, 1}, k2 = {2, 2, 2, 2};
  const V4 r0 = __builtin_shuffle(Bx, k0) * t, r1 = __builtin_shuffle(Bx, k1) * t,
           r2 = __builtin_shuffle(Bx, k2) * t;
  const V4 by[3] = {__builtin_shuffle(By, k0), __builtin_shuffle(By, k1), __builtin_shuffle(By, k2)};
  double* row = acc + (static_cast<size_t>(jy - 1) * nfx + (jx - 1)) * 4;
  const size_t stride = static_cast<size_t>(nfx) * 4;
  for (int qy = 0; qy < 3; ++qy, row += stride) {
    V4* node = reinterpret_cast<V4*>(row);
    node[0] += by[qy] * r0;
    node[1] += by[qy] * r1;
    node[2] += by[qy] * r2;
  }
}

// The batch: one bucket per key = 2 band + part (band: 8 fine rows of the
// grid; part: 0 contact, 1 kinetic), each a run of terms (fx, fy, tensor: 6
// doubles) appended snapshot after snapshot, so a bucket holds its terms in
// snapshot order with no sort and no chunk bookkeeping.  The buckets are
// regions of one arena, sized once from the first snapshot for a whole
// batch (sizeBuckets), and never shrink.  (Grown from empty by doubling,
// 54 separate buckets faulted in ~4 MB of fresh 4 kB pages for ~1.2 MB of
// terms in the paper scene; one arena in huge pages is one or two faults:
// huge_pages.h.)
constexpr int kTermLen = 6;  // fx, fy, xx, xy, yx, yy

constexpr int kBandShift = 3;  // a band is 1 << kBandShift = 8 fine rows

int bucketCount(const FineStressGrid& f) { return 2 * ((f.nfy >> kBandShift) + 1); }
// The bucket of a term at fine row coordinate fy (>= 0): part 0 contact, 1 kinetic.
inline int bucketOf(double fy, int part) { return 2 * (static_cast<int>(fy) >> kBandShift) + part; }

// The terms batched before a flush (batchFull): kMinBatchBytes where the
// two grids fit in kCachedGridBytes, else the grids' own size.
size_t batchCapBytes(const FineStressGrid& f) {
  const size_t grid_bytes = (f.contact.size() + f.kinetic.size()) * sizeof(double);
  return grid_bytes <= kCachedGridBytes ? kMinBatchBytes : grid_bytes;
}

// Lays the buckets out in the arena with capacities `cap` (whole terms),
// keeping the terms they hold (bucket_len of each).
void layBuckets(FineStressGrid& f, const std::vector<size_t>& cap) {
  const size_t nk = cap.size();
  std::vector<size_t> off(nk);
  size_t total = 0;
  for (size_t q = 0; q < nk; ++q) {
    off[q] = total;
    total += cap[q];
  }
  std::vector<double, HugePageAllocator<double>> arena(total);  // not zeroed: terms are written before read
  if (f.bucket_off.size() == nk)
    for (size_t q = 0; q < nk; ++q)
      std::copy_n(f.arena.data() + f.bucket_off[q], f.bucket_len[q], arena.data() + off[q]);
  f.arena.swap(arena);
  f.bucket_off = std::move(off);
  f.bucket_cap = cap;
}

// New buckets, from one snapshot's count of terms per bucket (doubles): room
// for the snapshots a batch holds at that rate, and a quarter more
// (snapshots differ; a bucket that still fills up grows: growBucket).
void sizeBuckets(FineStressGrid& f, const std::vector<size_t>& count) {
  size_t per_snapshot = 0;
  for (size_t c : count) per_snapshot += c;
  const size_t cap = batchCapBytes(f) / sizeof(double);
  const size_t batch =
      per_snapshot == 0 ? 1 : std::min<size_t>(kMaxBatch, (cap + per_snapshot - 1) / per_snapshot);
  std::vector<size_t> caps(count.size());
  for (size_t q = 0; q < count.size(); ++q) caps[q] = (count[q] / kTermLen * batch * 5 / 4 + 64) * kTermLen;
  f.bucket_len.assign(count.size(), 0);
  layBuckets(f, caps);
}

// Bucket q is full: doubles it and every bucket at least half full (at
// least 256 more terms each), moving the arena.  (Doubling q alone, the
// paper scene's contact buckets, sized from a first snapshot with fewer
// contacts than later ones, grew one after another: 32 moves of the whole
// arena in 300 t0; now 7 in 1000 t0.)
void growBucket(FineStressGrid& f, int q) {
  std::vector<size_t> caps = f.bucket_cap;
  for (size_t k = 0; k < caps.size(); ++k)
    if (static_cast<int>(k) == q || 2 * f.bucket_len[k] >= caps[k])
      caps[k] = std::max(2 * caps[k], caps[k] + kTermLen * 256);
  layBuckets(f, caps);
}

// The snapshot's pass: every contact and every moving grain appended to
// its bucket, in one pass (fine coordinates, range check, key, tensor).
// (The earlier pass gathered the terms, counting-sorted them by band and
// copied them into a chunk: 83 instructions a contact, callgrind.)  Each
// accumulator receives, per band, every snapshot's terms in turn, each
// snapshot's in source order, as before: the same sums, bit for bit.
// Compiled for AVX-512, AVX2 and baseline x86-64 (simd_clones.h, chosen at
// load time by the CPU): the same multiplies and adds in the same order, no
// FMA, so the same sums bit for bit on every clone.
enum class GridKind { kPeriodic, kPlain, kFrame };  // whole box / cut at the edges / in the intruder frame

template <GridKind kKind>
__attribute__((always_inline)) inline void appendTerms(FineStressGrid& f, const Engine& e,
                                                       const StressGridSpec& g, double ox, double oy) {
  const State& s = e.state();
  const std::vector<ContactRecord>& recs = e.contacts();
  const ContactRecord* __restrict rec = recs.data();
  const int nc = static_cast<int>(recs.size()), ng = s.mobileEnd();
  const double lx = g.nx * g.cell, inv_lx = 1.0 / lx, inv_delta = 1.0 / f.delta, box = s.Lx;
  const double cx0 = ox + 0.5 * g.nx * g.cell;
  const double xmax = f.nfx - 2.0, ymax = f.nfy - 2.0;
  const double padx = f.pad_x, pady = f.pad_y;
  const int nkeys = bucketCount(f);
  const bool fresh = f.bucket_off.size() != static_cast<size_t>(nkeys);
  // each bucket's next free slot and end, as raw pointers (all re-read when
  // a growth moves the arena)
  f.bucket_ptr.resize(2 * static_cast<size_t>(nkeys));
  double** __restrict cur = f.bucket_ptr.data();
  double** __restrict lim = cur + nkeys;
  auto point = [&]() {
    for (int q = 0; q < nkeys; ++q) {
      cur[q] = f.arena.data() + f.bucket_off[q] + f.bucket_len[q];
      lim[q] = f.arena.data() + f.bucket_off[q] + f.bucket_cap[q];
    }
  };
  auto slot = [&](int q) {
    if (cur[q] == lim[q]) {
      for (int k = 0; k < nkeys; ++k)
        f.bucket_len[k] = static_cast<size_t>(cur[k] - (f.arena.data() + f.bucket_off[k]));
      growBucket(f, q);
      point();
    }
    double* out = cur[q];
    cur[q] += kTermLen;
    return out;
  };
  // the term's fine coordinates; false where it reaches no node
  auto fine = [&](double px, double py, double& fx, double& fy) {
    if (kKind == GridKind::kFrame) {
      px = cx0 + wrapDx(px - cx0, box) - ox;  // the periodic image nearest the grid's centre
    } else {
      px -= ox;
      if (kKind == GridKind::kPeriodic && !(px >= 0.0 && px < lx)) {  // mostly in [0, Lx) already
        px -= lx * std::floor(px * inv_lx);                           // into [0, Lx)
        if (px >= lx) px = 0.0;
      }
    }
    fx = px * inv_delta + padx;
    fy = (py - oy) * inv_delta + pady;
    return fx >= 1.0 && fy >= 1.0 && fx < xmax && fy < ymax;
  };
  const double *__restrict x = s.x.data(), *__restrict y = s.y.data(), *__restrict vxs = s.vx.data(),
                           *__restrict vys = s.vy.data(), *__restrict mass = s.mass.data();
  if (fresh) {
    // new buckets, sized from this snapshot's terms (every grain counted,
    // moving or not: the first snapshot may find the bed at rest)
    std::vector<size_t> count(nkeys, 0);
    for (int k = 0; k < nc; ++k) {
      double fx, fy;
      if (fine(rec[k].cx, rec[k].cy, fx, fy)) count[bucketOf(fy, 0)] += kTermLen;
    }
    for (int i = 0; i < ng; ++i) {
      double fx, fy;
      if (fine(x[i], y[i], fx, fy)) count[bucketOf(fy, 1)] += kTermLen;
    }
    sizeBuckets(f, count);
  }
  point();
  for (int k = 0; k < nc; ++k) {
    const double cx = rec[k].cx, cy = rec[k].cy, rx = rec[k].rx, ry = rec[k].ry, gx = rec[k].fx,
                 gy = rec[k].fy;
    double fx, fy;
    if (!fine(cx, cy, fx, fy)) continue;  // reaches no node
    double* __restrict out = slot(bucketOf(fy, 0));
    out[0] = fx;
    out[1] = fy;
    out[2] = rx * gx;
    out[3] = rx * gy;
    out[4] = ry * gx;
    out[5] = ry * gy;
  }
  for (int i = 0; i < ng; ++i) {
    const double vx = vxs[i], vy = vys[i];
    double fx, fy;
    if ((vx == 0.0 && vy == 0.0) || !fine(x[i], y[i], fx, fy)) continue;  // at rest: nothing to deposit
    double* __restrict out = slot(bucketOf(fy, 1));
    const double m = mass[i];
    const double mxy = m * vx * vy;
    out[0] = fx;
    out[1] = fy;
    out[2] = m * vx * vx;
    out[3] = mxy;
    out[4] = mxy;
    out[5] = m * vy * vy;
  }
  for (int q = 0; q < nkeys; ++q)
    f.bucket_len[q] = static_cast<size_t>(cur[q] - (f.arena.data() + f.bucket_off[q]));
  ++f.batched;
}

GD_SIMD_CLONES void depositSnapshot(FineStressGrid& f, const Engine& e, const StressGridSpec& g, double ox,
                                    double oy) {
  if (g.intruder_frame)
    appendTerms<GridKind::kFrame>(f, e, g, ox, oy);
  else if (f.periodic)
    appendTerms<GridKind::kPeriodic>(f, e, g, ox, oy);
  else
    appendTerms<GridKind::kPlain>(f, e, g, ox, oy);
}

bool batchFull(const FineStressGrid& f) {
  if (f.batched >= kMaxBatch) return true;
  size_t batched = 0;
  for (size_t len : f.bucket_len) batched += len;
  return batched * sizeof(double) >= batchCapBytes(f);
}

// Deposits the batched snapshots: band by band (its contacts, then its
// grains), so the fine grid is swept once per batch (batchFull: up to
// kMaxBatch snapshots)
// (its lines are read and written back once per batch, not once per
// snapshot: the deposits were bound by that traffic, ~4.6 MB a snapshot at
// the defaults), while each bucket is read front to back.
GD_SIMD_CLONES void flushBatch(const FineStressGrid& f, double* cacc, double* kacc) {
  if (f.batched == 0) return;
  const int nkeys = static_cast<int>(f.bucket_off.size());
  for (int q = 0; q < nkeys; ++q) {
    // two call sites, not one through a selected pointer: with one, GCC
    // formed the products Lx t one double at a time (callgrind)
    const double* t = f.arena.data() + f.bucket_off[q];
    const double* end = t + f.bucket_len[q];
    if (t < end) {
      // the rows its terms reach: band q / 2 holds nearest rows B b .. B b + B
      // (B = 8: fy in [B b, B b + B), rounded), each stencil one row either side
      std::vector<char>& used = q % 2 == 0 ? f.used_c : f.used_k;
      const int lo = (q / 2) << kBandShift, hi = lo + (1 << kBandShift);
      const int r0 = std::max(0, lo - 1), r1 = std::min(f.nfy - 1, hi + 1);
      std::fill(used.begin() + r0, used.begin() + r1 + 1, char{1});
    }
    if (q % 2 == 0) {
      for (; t < end; t += kTermLen)
        fineDeposit(f.nfx, t[0], t[1], *reinterpret_cast<const V4*>(t + 2), cacc);
    } else {
      for (; t < end; t += kTermLen)
        fineDeposit(f.nfx, t[0], t[1], *reinterpret_cast<const V4*>(t + 2), kacc);
    }
    f.bucket_len[q] = 0;
  }
  f.batched = 0;
}

}  // namespace stress_detail
}  // namespace granular_drag
