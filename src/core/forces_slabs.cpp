// The slab kernel: the force phase on several cores with the serial
// kernel's bits (compute.threads > 1, no sleeping; issue 12 item 2).  The
// dispatch and the other kernels are in forces.cpp.
#include <algorithm>
#include <cmath>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

// ---------------------------------------------------------------- design
//
// Used when compute.threads = T > 1 and sleeping is off.  Grains are
// numbered in cell order (packing.cpp, "Memory locality"), so a contiguous
// range of rows is a horizontal strip of the bed.  The rows are cut into T
// slabs (at multiples of kBlock, balanced by pairs + rows, once per list
// rebuild).  A row is a *boundary row* if some j of it lies in a later slab
// (the last cell rows of a slab, the grains on the bottom wall, whose disks
// are numbered last, and the intruder's row 0); every other row writes only
// into its own slab.
//   A. boundary rows in parallel: each pair's force on i, F_t, its ledger
//      shares and whether it touches go to a small buffer (spair_), the
//      history is updated;                                      (barrier)
//   B. one slab per thread: zero the slab's fx, fy, tq; subtract the
//      reactions of the cross pairs into it (pairs of earlier slabs'
//      boundary rows with j in this slab), in row order; then walk the
//      slab's rows in order exactly as forcesSerial does, the boundary rows
//      replayed from the buffer (reactions inside the slab written
//      directly, cross ones skipped, row sums and ledger shares in pair
//      order).
// For a particle j of slab s the serial loop adds the reactions of the
// rows before s first (in row order), then those of the rows of s, then
// its own row sum: phase B makes the same additions in the same order, so
// the state is bitwise the serial one for any thread count, and the
// ledger too (its per-block partials: blocks never straddle a slab; a
// stored share is the ledger's own increment from +0, and adding the +0
// shares of the other two sums is exact, those sums never being -0).
// One parallel region, one barrier inside; the buffer holds only the
// boundary rows' pairs (a few cell rows per slab edge).
void Engine::ensureSlabs() {
  if (slabs_for_rebuild_ == nl_.rebuilds() && !slab_row_.empty()) return;
  slabs_for_rebuild_ = nl_.rebuilds();
  const int n = s_.size(), T = nt_;
  const int32_t* start = nl_.start.data();
  const int32_t* nbr = nl_.nbr.data();
  const int nb = (n + kBlock - 1) / kBlock;
  // slab edges: the first block edge whose cost before reaches s/T of the
  // total; the cost of a row, in rough instructions: 20 + 15 per listed
  // pair + 65 per touching pair (slabs of equal rows + pairs left slab 0
  // 12 % heavier, callgrind, N = 2e4: the contacts are not spread evenly).
  // The edges change no result, only the balance.
  slab_cost_.assign(nb + 1, 0.0);
  const PairView pairs(s_, nl_);
  for (int i = 0; i < n; ++i) {
    int touching = 0;
    forEachPairInRow(pairs, i, [&](const ListPair& p) { touching += p.touching(); });
    slab_cost_[i / kBlock + 1] += 20.0 + 15.0 * (start[i + 1] - start[i]) + 65.0 * touching;
  }
  for (int b = 0; b < nb; ++b) slab_cost_[b + 1] += slab_cost_[b];
  slab_row_.assign(T + 1, n);
  slab_row_[0] = 0;
  int b = 0;
  for (int sl = 1; sl < T; ++sl) {
    const double target = slab_cost_[nb] * sl / T;
    while (b < nb && slab_cost_[b] < target) ++b;
    slab_row_[sl] = std::min(n, b * kBlock);
  }
  // boundary rows and their buffer slots
  brow_.clear();
  brow_off_.clear();
  bslab_.assign(T + 1, 0);
  int q = 0;
  for (int sl = 0; sl < T; ++sl) {
    bslab_[sl] = static_cast<int32_t>(brow_.size());
    for (int i = slab_row_[sl]; i < slab_row_[sl + 1]; ++i)
      if (start[i + 1] > start[i] && nbr[start[i + 1] - 1] >= slab_row_[sl + 1]) {
        brow_.push_back(i);
        brow_off_.push_back(q);
        q += start[i + 1] - start[i];
      }
  }
  bslab_[T] = static_cast<int32_t>(brow_.size());
  brow_off_.push_back(q);
  spair_.resize(q);
  // cross pairs per target slab, in row order (a stable counting sort)
  auto slabOf = [&](int j) {
    return static_cast<int>(std::upper_bound(slab_row_.begin(), slab_row_.end(), j) - slab_row_.begin()) - 1;
  };
  xstart_.assign(T + 2, 0);
  for (int pass = 0; pass < 2; ++pass) {
    for (int sl = 0; sl < T; ++sl)
      for (int r = bslab_[sl]; r < bslab_[sl + 1]; ++r) {
        const int i = brow_[r];
        for (int k = start[i]; k < start[i + 1]; ++k) {
          const int j = nbr[k];
          const int slot = brow_off_[r] + (k - start[i]);
          if (pass == 0) spair_[slot].j = j;
          if (j < slab_row_[sl + 1]) continue;
          const int sj = slabOf(j);
          if (pass == 0)
            ++xstart_[sj + 2];
          else
            xq_[xstart_[sj + 1]++] = slot;
        }
      }
    if (pass == 0) {
      for (int sl = 0; sl < T; ++sl) xstart_[sl + 2] += xstart_[sl + 1];
      xq_.resize(xstart_[T + 1]);
    }
  }
  xstart_.pop_back();  // the fill cursors have become the starts
}

// The two phases are functions of their own, called from inside the one
// parallel region: each sets up its __restrict locals as forcesSerial does
// (inside an OpenMP-outlined body the compiler sees only the shared
// pointers and must assume fx[j] may alias them; that cost the slab kernel
// 21 % more instructions than the serial one, callgrind, N = 2e4).
template <bool Friction, bool Ledger>
double Engine::slabBoundaryRow(int r) {
  const State& s = s_;
  const ContactParams c = cp_;
  const double dt = dt_;
  const double* __restrict vx = s.vpx.data();
  const double* __restrict vy = s.vpy.data();
  const double* __restrict w = s.wp.data();
  const double* __restrict rad = s.radius.data();
  double* __restrict hist = nl_.history.data();
  SlabPair* __restrict sp = spair_.data();
  const int i = brow_[r];
  const int base = brow_off_[r] - nl_.start[i];  // slot of pair k: base + k
  const double vxi = vx[i], vyi = vy[i], wi = w[i], ai = rad[i];
  double max_ov = 0;
  forEachPairInRow(PairView(s, nl_), i, [&](const ListPair& p) {
    const int j = p.j, k = p.k;
    SlabPair& o = sp[base + k];
    if (!p.touching()) {
      double ls = 0;
      separatePair<Friction, Ledger>(c, hist[k], ls);
      o.touching = false;
      if constexpr (Ledger) {
        o.ln = 0.0;
        o.lt = 0.0;
        o.ls = ls;
      }
      return;
    }
    const PairEval e = evaluatePair<Friction>(c, dt, p.dx, p.dy, p.r2, p.cut, vxi - vx[j], vyi - vy[j], ai,
                                              rad[j], wi, w[j], Friction ? hist[k] : 0.0);
    max_ov = std::max(max_ov, e.delta);
    o.touching = true;
    o.fx = e.Fx;
    o.fy = e.Fy;
    if constexpr (Friction) {
      o.ft = e.pf.ft;
      hist[k] = e.pf.xi;
    }
    if constexpr (Ledger) {
      double ln = 0, lt = 0, ls = 0;
      ledgerPair<Friction>(c, dt, e, ln, lt, ls);
      o.ln = ln;
      o.lt = lt;
      o.ls = ls;
    }
  });
  return max_ov;
}

template <bool Friction, bool Ledger>
double Engine::slabRows(int sl) {
  State& s = s_;
  const int n = s.size();
  const ContactParams c = cp_;
  const double dt = dt_;
  double* __restrict fx = s.fx.data();
  double* __restrict fy = s.fy.data();
  double* __restrict tq = s.tq.data();
  const double* __restrict vx = s.vpx.data();
  const double* __restrict vy = s.vpy.data();
  const double* __restrict w = s.wp.data();
  const double* __restrict rad = s.radius.data();
  double* __restrict hist = nl_.history.data();
  const int32_t* __restrict start = nl_.start.data();
  const SlabPair* __restrict sp = spair_.data();
  const int32_t* __restrict brow = brow_.data();
  const int32_t* __restrict boff = brow_off_.data();
  double* __restrict blk = blk_.data();
  const int r0 = slab_row_[sl], r1 = slab_row_[sl + 1];
  std::fill(fx + r0, fx + r1, 0.0);
  std::fill(fy + r0, fy + r1, 0.0);
  std::fill(tq + r0, tq + r1, 0.0);
  for (int x = xstart_[sl], xe = xstart_[sl + 1]; x < xe; ++x) {
    const SlabPair& o = sp[xq_[x]];
    if (!o.touching) continue;
    fx[o.j] -= o.fx;
    fy[o.j] -= o.fy;
    if constexpr (Friction) tq[o.j] -= rad[o.j] * o.ft;
  }
  double max_ov = 0, d_n = 0, d_t = 0, d_s = 0;
  int b = bslab_[sl];
  const int be = bslab_[sl + 1];
  const PairView pairs(s, nl_);
  for (int i = r0; i < r1; ++i) {
    const double vxi = vx[i], vyi = vy[i], wi = w[i], ai = rad[i];
    double fxi = 0, fyi = 0, tqi = 0;
    if (b < be && brow[b] == i) {
      // a boundary row: replay its pairs from the buffer
      const int base = boff[b] - start[i];
      ++b;
      for (int k = start[i], ke = start[i + 1]; k < ke; ++k) {
        const SlabPair& o = sp[base + k];
        if constexpr (Ledger) {
          d_n += o.ln;
          d_t += o.lt;
          d_s += o.ls;
        }
        if (!o.touching) continue;
        const int j = o.j;
        const bool own = j < r1;
        fxi += o.fx;
        fyi += o.fy;
        if (own) {
          fx[j] -= o.fx;
          fy[j] -= o.fy;
        }
        if constexpr (Friction) {
          tqi -= ai * o.ft;
          if (own) tq[j] -= rad[j] * o.ft;
        }
      }
    } else {
      // every j of this row is in this slab: the serial body
      forEachPairInRow(pairs, i, [&](const ListPair& p) {
        const int j = p.j, k = p.k;
        if (!p.touching()) {
          separatePair<Friction, Ledger>(c, hist[k], d_s);
          return;
        }
        const double aj = rad[j];
        const PairEval e = evaluatePair<Friction>(c, dt, p.dx, p.dy, p.r2, p.cut, vxi - vx[j], vyi - vy[j],
                                                  ai, aj, wi, w[j], Friction ? hist[k] : 0.0);
        max_ov = std::max(max_ov, e.delta);
        fxi += e.Fx;
        fyi += e.Fy;
        fx[j] -= e.Fx;
        fy[j] -= e.Fy;
        if constexpr (Friction) {
          hist[k] = e.pf.xi;
          tqi -= ai * e.pf.ft;
          tq[j] -= aj * e.pf.ft;
        }
        if constexpr (Ledger) ledgerPair<Friction>(c, dt, e, d_n, d_t, d_s);
      });
    }
    fx[i] += fxi;
    fy[i] += fyi;
    tq[i] += tqi;
    if constexpr (Ledger) {
      if ((i + 1) % kBlock == 0 || i == n - 1) {
        const int bl = i / kBlock;
        blk[3 * bl] = d_n;
        blk[3 * bl + 1] = d_t;
        blk[3 * bl + 2] = d_s;
        d_n = d_t = d_s = 0;
      }
    }
  }
  return max_ov;
}

// Before a force phase of the slab kernel (one thread): the slabs of the
// current list, the ledger's block buffer; the boundary rows' count.
int Engine::slabsPrepare() {
  ensureSlabs();
  const int nb = (s_.size() + kBlock - 1) / kBlock;
  if (static_cast<int>(blk_.size()) < 3 * nb) blk_.resize(3 * nb);
  return static_cast<int>(brow_.size());
}

// After it (one thread): finishForces, and the ledger's block partials
// summed in block order.
template <bool Ledger>
void Engine::slabsFinish(double max_ov) {
  finishForces(max_ov);
  if constexpr (Ledger) {
    const int nb = (s_.size() + kBlock - 1) / kBlock;
    const double* blk = blk_.data();
    double t_n = 0, t_t = 0, t_s = 0;
    for (int b = 0; b < nb; ++b) {
      t_n += blk[3 * b];
      t_t += blk[3 * b + 1];
      t_s += blk[3 * b + 2];
    }
    ledger_.dissipated_normal += t_n;
    ledger_.dissipated_tangential += t_t;
    ledger_.dissipated_sliding += t_s;
  }
}
template void Engine::slabsFinish<true>(double);
template void Engine::slabsFinish<false>(double);

template <bool Friction, bool Ledger>
void Engine::forcesSlabs() {
  const int nbrow = slabsPrepare();
  const int T = nt_;
  double max_ov = 0;
#pragma omp parallel num_threads(T)
  {
    // A. the boundary rows into the buffer
#pragma omp for schedule(dynamic, 4) reduction(max : max_ov)
    for (int r = 0; r < nbrow; ++r) max_ov = std::max(max_ov, slabBoundaryRow<Friction, Ledger>(r));
      // (implicit barrier) B. one slab per thread, in the serial order
#pragma omp for schedule(static, 1) reduction(max : max_ov)
    for (int sl = 0; sl < T; ++sl) max_ov = std::max(max_ov, slabRows<Friction, Ledger>(sl));
  }
  slabsFinish<Ledger>(max_ov);
}

template double Engine::slabBoundaryRow<true, true>(int);
template double Engine::slabBoundaryRow<true, false>(int);
template double Engine::slabBoundaryRow<false, true>(int);
template double Engine::slabBoundaryRow<false, false>(int);
template double Engine::slabRows<true, true>(int);
template double Engine::slabRows<true, false>(int);
template double Engine::slabRows<false, true>(int);
template double Engine::slabRows<false, false>(int);
template void Engine::forcesSlabs<true, true>();
template void Engine::forcesSlabs<true, false>();
template void Engine::forcesSlabs<false, true>();
template void Engine::forcesSlabs<false, false>();

}  // namespace granular_drag
