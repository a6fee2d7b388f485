// The stress grid's fast method (StressMethod::kFast, the scheduler's
// default), its fine grid: the spacing, the smoothing weights (the exact
// deposit's, prefiltered for the spline deposit), the grid's build, and the
// once-per-window smoothing onto the coarse grid.  The batch that puts each
// snapshot's terms on this grid is stress_batch.cpp.  The design and its
// measured error and cost are in observables.h and docs/PERFORMANCE.md
// ("Stress grid"); the window arithmetic it shares with the exact deposit
// is declared in stress_fine.h.
#include "stress_fine.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "granular_drag/core/engine.h"
#include "simd_clones.h"

namespace granular_drag {
namespace stress_detail {

// Fine nodes per cell for a kernel of width w on cells h: the spline
// interpolation error of one kernel is ~0.033 (delta/w)^3 of its peak per
// axis, delta = h/M (1.6e-4 at delta = w/6; the prefilter's note below).
// The rule: delta <= w/6, within 5 %.  The slack is for the cell's fit to
// the box (StressGridSpec::wholeBox: h = Lx/nx, 1.0037 d for the requested
// 1 d in the paper scene), which under a strict delta <= w/6 made M = 4
// there instead of 3 (16/9 the fine nodes, for an error that the fit moves
// by 1 %); at the edge of the slack the error is (1.05)^3 = 1.16x that of
// w/6.  Measured on a bed (StressFast tests, docs/PERFORMANCE.md, "Stress
// grid"): <= 2.3e-4 of the field's largest value at every tested setting,
// the 1e-3 bound (delta <= w/4, M = 2 at the defaults: 1.4e-4 there, but
// 8.7e-4 at cell 0.5 / w 1, too near the bound).  0: a kernel narrower than
// half a cell (M would pass 12; the exact deposit is cheap there: <= 6 x 6
// nodes): use kExact.
int fineFactor(const StressGridSpec& g) {
  if (!(g.kernel_width >= 0.5 * g.cell)) return 0;
  return std::max(1, static_cast<int>(std::ceil(6.0 * g.cell / (1.05 * g.kernel_width))));
}

bool sameSpec(const StressGridSpec& a, const StressGridSpec& b) {
  return a.origin_x == b.origin_x && a.origin_y == b.origin_y && a.cell == b.cell && a.nx == b.nx &&
         a.ny == b.ny && a.kernel_width == b.kernel_width && a.intruder_frame == b.intruder_frame;
}

// The exact deposit's weights for a point at fine node j of one axis (at
// (j - pad) delta from the grid's first edge, grid-local coordinates, any
// j, margins and beyond): coarse nodes lo .. lo + span - 1 (axisWeights, the
// same window), cut to the grid unless periodic, normalised over what they
// reach (all zero where they reach nothing: the exact deposit drops it too).
int sampleNode(int j, int pad, double delta, int ncoarse, bool periodic, double h, double inv_w2,
               double step2, int rc, double* g) {
  const int span = 2 * rc + 2;
  const int l = axisWeights((j - pad) * delta, 0.0, h, inv_w2, step2, rc, g);
  double sum = 0;
  for (int q = 0; q < span; ++q) {
    const int n = l + q;
    if (!periodic && (n < 0 || n >= ncoarse)) g[q] = 0.0;
    sum += g[q];
  }
  const double inv = sum > 0 ? 1.0 / sum : 0.0;
  for (int q = 0; q < span; ++q) g[q] *= inv;
  return l;
}

// The quadratic B-spline's prefilter: the deposit spreads a term over three
// fine nodes with B-spline weights (fineDeposit, stress_batch.cpp), so the smoothing needs,
// for each coarse node X, the spline coefficients c_j(X) whose spline
//   sum_j c_j(X) B(u - j) = W(u -> X)
// interpolates the exact deposit's weight at the fine nodes, i.e.
// (c_{j-1} + 6 c_j + c_{j+1}) / 8 = W(j -> X).  Its inverse is the
// symmetric filter a_k = sqrt(2) z^|k|, z = 2 sqrt(2) - 3 (Unser, Aldroubi
// and Eden, "B-spline signal processing I", IEEE Trans. Signal Process. 41
// (1993) 821; the taps sum to 1), cut at |k| <= kPrefilterHalf, where
// |a_k| < 1e-18.
// Why a spline: interpolating the Gaussian between fine nodes, the
// prefiltered quadratic spline is more accurate than local cubic Lagrange
// weights at the same spacing (max error / peak of one kernel at
// delta = w/6: 1.6e-4 against 2.1e-4; a 1D model of the whole method:
// 8.2e-5 against 1.1e-4) with 3 x 3 fine nodes a term instead of 4 x 4
// (docs/PERFORMANCE.md, "Stress grid", fifth pass).
constexpr int kPrefilterHalf = 24;

// Builds the smoothing weights of one axis: fine node j reaches coarse
// nodes lo[j] .. lo[j] + span - 1 with c_j(X), the prefiltered exact
// weights, kept where the exact deposit's own weight is nonzero (a term
// never reaches a coarse node the exact deposit leaves out; the dropped
// tail is < 1e-6 of the peak at nodes inside the grid) and renormalised to
// the exact weights' sum (1, or 0 where nothing is reached), so that every
// term's weights still sum to one and the integral stays the virial to
// round-off.  (In the margins of a cut grid the exact weights jump where a
// point stops reaching the grid; next to the jump the spline, like the
// cubic stencil before it, is not exact: measured in the intruder-frame
// test, 1.9e-4 of the field's largest value at M = 3, 5.7e-5 at M = 4.)
void buildAxis(int nf, int pad, double delta, int ncoarse, bool periodic, double h, double inv_w2,
               double step2, int rc, std::vector<int>& lo, std::vector<double>& w) {
  const int span = 2 * rc + 2, K = kPrefilterHalf, ns = nf + 2 * K;
  // samples of nodes -K .. nf + K - 1 (beyond the margins a cut axis
  // reaches nothing; a periodic one keeps its unwrapped coarse indices)
  std::vector<int> slo(ns);
  std::vector<double> sw(static_cast<size_t>(ns) * span);
  for (int j = -K; j < nf + K; ++j)
    slo[j + K] = sampleNode(j, pad, delta, ncoarse, periodic, h, inv_w2, step2, rc,
                            sw.data() + static_cast<size_t>(j + K) * span);
  double a[kPrefilterHalf + 1];
  const double z = 2.0 * std::sqrt(2.0) - 3.0;
  a[0] = std::sqrt(2.0);
  for (int k = 1; k <= K; ++k) a[k] = a[k - 1] * z;
  lo.assign(nf, 0);
  w.assign(static_cast<size_t>(nf) * span, 0.0);
  for (int j = 0; j < nf; ++j) {
    const int l = slo[j + K];
    const double* own = sw.data() + static_cast<size_t>(j + K) * span;
    double* c = w.data() + static_cast<size_t>(j) * span;
    double target = 0, sum = 0;
    for (int q = 0; q < span; ++q) {
      target += own[q];
      if (own[q] == 0.0) continue;
      double v = 0;
      for (int k = -K; k <= K; ++k) {
        const int n = j + k + K, qq = l + q - slo[n];
        if (qq >= 0 && qq < span) v += a[k < 0 ? -k : k] * sw[static_cast<size_t>(n) * span + qq];
      }
      c[q] = v;
      sum += v;
    }
    const double scale = sum != 0.0 ? target / sum : 0.0;
    for (int q = 0; q < span; ++q) c[q] *= scale;
    lo[j] = l;
  }
}

// Builds the gather lists of the x pass: for each coarse column, the fine columns
// that reach it (wrapped where periodic) and their weights, in ascending
// fine column, the order in which the scatter this replaced added them.
// Left out: zero weights (a cut grid's nodes past its edge) and, where
// periodic, the ghost columns (all zero once folded onto their partners).
void buildGather(FineStressGrid& f, const StressGridSpec& g, bool periodic) {
  const int period = g.nx * f.M;
  std::vector<std::vector<std::pair<int, double>>> by_col(g.nx);
  for (int jx = 0; jx < f.nfx; ++jx) {
    const int p = jx - f.pad_x;
    if (periodic && (p < 0 || p >= period)) continue;
    for (int q = 0; q < f.span; ++q) {
      const double w = f.w_x[static_cast<size_t>(jx) * f.span + q];
      const int n = f.lo_x[jx] + q;
      if (w == 0.0 || (!periodic && (n < 0 || n >= g.nx))) continue;
      by_col[periodic ? ((n % g.nx) + g.nx) % g.nx : n].push_back({jx, w});
    }
  }
  f.xg_start.assign(g.nx + 1, 0);
  f.xg_col.clear();
  f.xg_w.clear();
  for (int ix = 0; ix < g.nx; ++ix) {
    for (const auto& cw : by_col[ix]) {
      f.xg_col.push_back(cw.first);
      f.xg_w.push_back(cw.second);
    }
    f.xg_start[ix + 1] = static_cast<int>(f.xg_col.size());
  }
}

// (Re)builds the fine grid for spec g when it or the box changed, else
// leaves it as it is (StressField::reset zeroes the accumulators for a new
// window).  Allocates only when the spec or the box changes.
void prepareFine(FineStressGrid& f, const StressGridSpec& g, bool periodic, double lx) {
  if (f.M > 0 && sameSpec(f.built, g) && f.periodic == periodic && f.built_lx == lx) return;
  const int M = fineFactor(g);
  const double h = g.cell, w = g.kernel_width;
  const int rc = std::min(kMaxHalf, static_cast<int>(std::ceil(3.0 * w / h)));
  f.M = M;
  f.delta = h / M;
  f.periodic = periodic;
  f.span = 2 * rc + 2;
  f.built = g;
  f.built_lx = lx;
  // margins: a point reaches the grid from up to (rc + 1) h outside it, and
  // its stencil takes one fine node either side of the nearest (3 fine
  // nodes of slack)
  const int margin = (rc + 1) * M + 3;
  f.pad_x = periodic ? 2 : margin;
  f.nfx = periodic ? g.nx * M + 4 : g.nx * M + 2 * margin + 1;
  f.pad_y = margin;
  f.nfy = g.ny * M + 2 * margin + 1;
  const double inv_w2 = 1.0 / (w * w), step2 = std::exp(-2.0 * h * h * inv_w2);
  buildAxis(f.nfx, f.pad_x, f.delta, g.nx, periodic, h, inv_w2, step2, rc, f.lo_x, f.w_x);
  buildGather(f, g, periodic);
  buildAxis(f.nfy, f.pad_y, f.delta, g.ny, false, h, inv_w2, step2, rc, f.lo_y, f.w_y);
  const size_t n = static_cast<size_t>(f.nfx) * f.nfy * 4;
  // 8 doubles of slack: the accumulators start on a cache line, so no
  // 32-byte row access of a deposit is split across two lines
  f.contact.assign(n + 8, 0.0);
  f.kinetic.assign(n + 8, 0.0);
  auto align = [](const auto& v) {
    return static_cast<size_t>((64 - reinterpret_cast<uintptr_t>(v.data()) % 64) % 64) / sizeof(double);
  };
  f.c_off = align(f.contact);
  f.k_off = align(f.kinetic);
  f.arena.clear();  // terms batched for another grid: dropped with the accumulators
  f.bucket_off.clear();
  f.bucket_cap.clear();
  f.bucket_len.clear();
  f.batched = 0;
  f.used_c.assign(f.nfy, 0);
  f.used_k.assign(f.nfy, 0);
  f.rows.assign(static_cast<size_t>(g.ny) * f.nfx * 4, 0.0);
}

// Zeroes fine row jy of an accumulator if it is marked used, and unmarks it.
inline void zeroUsedRow(const FineStressGrid& f, double* acc, std::vector<char>& used, int jy) {
  if (!used[jy]) return;
  const size_t rowlen = static_cast<size_t>(f.nfx) * 4;
  std::fill(acc + jy * rowlen, acc + (jy + 1) * rowlen, 0.0);
  used[jy] = 0;
}

// The x pass of B coarse rows iy0 .. iy0 + B - 1 of the y pass's result
// (f.rows, scaled): each output node the sum over its gather list.
template <int B>
__attribute__((always_inline)) inline void gatherRows(const FineStressGrid& f, const StressGridSpec& g,
                                                      int iy0, std::vector<double>* out[4]) {
  const size_t rowlen = static_cast<size_t>(f.nfx) * 4;
  const double* __restrict r = f.rows.data() + static_cast<size_t>(iy0) * rowlen;
  const int* __restrict col = f.xg_col.data();
  const double* __restrict wt = f.xg_w.data();
  double *o0 = out[0]->data(), *o1 = out[1]->data(), *o2 = out[2]->data(), *o3 = out[3]->data();
  for (int ix = 0; ix < g.nx; ++ix) {
    V4 a[B];
    for (V4& v : a) v = (V4){0.0, 0.0, 0.0, 0.0};
    for (int e = f.xg_start[ix]; e < f.xg_start[ix + 1]; ++e) {
      const double w = wt[e];
      const double* t = r + static_cast<size_t>(col[e]) * 4;
      for (int b = 0; b < B; ++b) a[b] += w * *reinterpret_cast<const V4*>(t + b * rowlen);
    }
    for (int b = 0; b < B; ++b) {
      const size_t at = static_cast<size_t>(iy0 + b) * g.nx + ix;
      o0[at] = a[b][0];
      o1[at] = a[b][1];
      o2[at] = a[b][2];
      o3[at] = a[b][3];
    }
  }
}

// Smooths one fine accumulator into four coarse arrays, times `scale`:
// rows = W_y F (fine rows -> coarse rows), then out = rows W_x^T.
GD_SIMD_CLONES void smoothFine(const FineStressGrid& f, const StressGridSpec& g, double* acc,
                               std::vector<char>& used, double scale, std::vector<double>* out[4],
                               bool consume) {
  const int nfx = f.nfx, nfy = f.nfy, span = f.span;
  const size_t rowlen = static_cast<size_t>(nfx) * 4;
  // y pass, gathered: each coarse row's sum over the fine rows that reach
  // it, 32 doubles at a time in registers (one store per 32 doubles instead
  // of a read and a write per fine row: ~30 % fewer instructions), the
  // fine rows in ascending order from +0, as the scattered pass added them
  // (the same bits).  Fine rows never written (the margins) are skipped; a
  // written row that sums to zero adds w * 0 = +-0 to a sum that started
  // at +0, which changes no bit.
  f.y_src.resize(nfy);
  f.y_w.resize(nfy);
  int j0 = 0;  // the first fine row that can reach the coarse row (lo_y is nondecreasing)
  int z = 0;   // consume: the fine rows before z are done with, zeroed
  for (int iy = 0; iy < g.ny; ++iy) {
    while (j0 < nfy && f.lo_y[j0] + span <= iy) ++j0;
    if (consume)
      for (; z < j0; ++z) zeroUsedRow(f, acc, used, z);  // read by no coarse row from iy on
    int n = 0;
    for (int jy = j0; jy < nfy && f.lo_y[jy] <= iy; ++jy) {
      const double w = f.w_y[static_cast<size_t>(jy) * span + (iy - f.lo_y[jy])];
      if (!used[jy] || w == 0.0) continue;
      f.y_src[n] = acc + jy * rowlen;
      f.y_w[n++] = w * scale;
    }
    const double* const* __restrict ys = f.y_src.data();
    const double* __restrict yw = f.y_w.data();
    double* __restrict dst = f.rows.data() + iy * rowlen;
    size_t k = 0;
    for (; k + 32 <= rowlen; k += 32) {
      V4 a[8];
      for (V4& v : a) v = (V4){0.0, 0.0, 0.0, 0.0};
      for (int m = 0; m < n; ++m) {
        const V4* src = reinterpret_cast<const V4*>(ys[m] + k);
        const double w = yw[m];
        for (int c = 0; c < 8; ++c) a[c] += w * src[c];
      }
      V4* o = reinterpret_cast<V4*>(dst + k);
      for (int c = 0; c < 8; ++c) o[c] = a[c];
    }
    for (; k < rowlen; k += 4) {
      V4 a = {0.0, 0.0, 0.0, 0.0};
      for (int m = 0; m < n; ++m) a += yw[m] * *reinterpret_cast<const V4*>(ys[m] + k);
      *reinterpret_cast<V4*>(dst + k) = a;
    }
  }
  if (consume)
    for (; z < nfy; ++z) zeroUsedRow(f, acc, used, z);
  if (f.periodic) {
    // fold the ghost columns onto their periodic partners
    const int period = g.nx * f.M;
    for (int iy = 0; iy < g.ny; ++iy) {
      double* r = f.rows.data() + iy * rowlen;
      for (int jx = 0; jx < nfx; ++jx) {
        const int p = jx - f.pad_x;
        if (p >= 0 && p < period) continue;
        const int to = ((p % period) + period) % period + f.pad_x;
        for (int k = 0; k < 4; ++k) {
          r[to * 4 + k] += r[jx * 4 + k];
          r[jx * 4 + k] = 0.0;
        }
      }
    }
  }
  // x pass, gathered: each coarse node's sum over the fine columns that
  // reach it (xg_*, ascending, as the scatter this replaced added them: the
  // same bits), B coarse rows at a time, so that B independent sums are in
  // flight (one sum alone waits on its adds' latency; the scatter's
  // read-modify-writes of the output row waited on its stores).  The rows
  // are scaled by 1 / h^2 first (the same product a term t * inv_area).
  const double inv_area = 1.0 / (g.cell * g.cell);
  for (size_t k = 0; k < static_cast<size_t>(g.ny) * rowlen; ++k) f.rows[k] *= inv_area;
  int iy = 0;
  for (; iy + 8 <= g.ny; iy += 8) gatherRows<8>(f, g, iy, out);
  for (; iy + 4 <= g.ny; iy += 4) gatherRows<4>(f, g, iy, out);
  for (; iy + 2 <= g.ny; iy += 2) gatherRows<2>(f, g, iy, out);
  for (; iy < g.ny; ++iy) gatherRows<1>(f, g, iy, out);
}

void clearFine(const FineStressGrid& f) {
  for (int jy = 0; jy < f.nfy; ++jy) {
    zeroUsedRow(f, f.contactAcc(), f.used_c, jy);
    zeroUsedRow(f, f.kineticAcc(), f.used_k, jy);
  }
}

}  // namespace stress_detail
}  // namespace granular_drag
