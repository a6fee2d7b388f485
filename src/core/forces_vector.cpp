// The vectorised force kernel: the serial kernel's results, bit for bit, in
// two passes (docs/PERFORMANCE.md, "The kernel at t_c/50").
//
// The serial kernel (forces.cpp) evaluates each listed pair inside its row
// loop: a data-dependent branch (in contact or not, about a third of the
// listed pairs are not) and a scalar law per pair.  Here:
//
//   1. law pass, flat over the pairs k of the list (owner i = own[k], j =
//      nbr[k]): the geometry and the whole contact law (contact.h, the same
//      evaluatePair) for every pair, in contact or not, both outcomes
//      computed and one kept by a select.  No branch, so the compiler
//      vectorises it (4 pairs per AVX2 instruction; gathers for the
//      particle data).  It writes each pair's force on i, F_t and overlap
//      (and, with the ledger, its three ledger shares; on a recording step,
//      r_ij and the contact point) to per-pair buffers, and the new
//      tangential stretch to the history.  A pair out of contact
//      gets force 0 and overlap -1.
//   2. sum pass, the serial loop's own order (rows in order, pairs in row
//      order): fxi += F, fx[j] -= F, the row's sum to fx[i], the ledger's
//      per-block partial sums.  A pair out of contact adds +0.0, which
//      changes nothing: an accumulator that starts at +0.0 never becomes
//      -0.0 under round-to-nearest addition, and x - 0.0 = x for every x.
//
// Every pair's numbers are those of evaluatePair (IEEE arithmetic is the
// same per lane as in scalar code, no FMA is enabled, -fno-trapping-math
// only lets both arms of a select be computed), and the sums are the serial
// ones in the serial order, so the state and the ledger are bitwise those of
// forcesSerial (test Kernels.VectorMatchesSerialBitwise and the golden
// hashes).  Used for the serial steps (the default), recording ones too
// (Record: the contact records of the serial kernel, in its order, for the
// stress observables); sleeping and threads > 1 keep their kernels.
//
// The two passes run chunk by chunk (whole rows, at most kChunkPairs = 2048
// pairs, about 110 kB of buffers), so what the law pass writes is still in
// cache when the sum pass reads it.  The law pass is compiled for AVX-512,
// AVX2 and baseline x86-64 (simd_clones.h, chosen at load time).  The pair
// owners are recomputed after each list rebuild; the buffers grow only if a
// row outgrows a chunk (nothing allocated per step).
#include <algorithm>
#include <cmath>
#include <cstring>

#include "granular_drag/core/contact_record.h"
#include "granular_drag/core/engine.h"
#include "simd_clones.h"

namespace granular_drag {

namespace {

struct LawArrays {
  const int32_t* own;
  const int32_t* nbr;
  const double *x, *y, *rad, *vx, *vy, *w;
  double* hist;
  double *fx, *fy, *ft, *ov;  // per pair: force on i, F_t, overlap (-1: apart)
  double *dn, *dt, *ds;       // per pair ledger shares (Ledger only)
  double *rx, *ry, *cx, *cy;  // per pair r_i - r_j and the contact point (Record only)
};

template <bool Friction, bool Ledger, bool Record>
__attribute__((always_inline)) inline void lawPassOf(
    int k0, int k1, const int32_t* __restrict own, const int32_t* __restrict nbr, const double* __restrict x,
    const double* __restrict y, const double* __restrict rad, const double* __restrict vx,
    const double* __restrict vy, const double* __restrict w, double* __restrict hist, double* __restrict pfx,
    double* __restrict pfy, double* __restrict pft, double* __restrict pov, double* __restrict pdn,
    double* __restrict pdt, double* __restrict pds, double* __restrict prx, double* __restrict pry,
    double* __restrict pcx, double* __restrict pcy, const ContactParams& c, double dt, double Lx) {
  const double halfLx = 0.5 * Lx;
  // the output arrays are the chunk's own buffers and the history, none
  // aliasing the particle data: without the pragma, GCC versions the loop
  // with a runtime alias check per pair of arrays and gives up on the
  // recording variant (more arrays than its limit of checks)
#pragma GCC ivdep
  for (int k = k0; k < k1; ++k) {
    const int i = own[k], j = nbr[k];
    const int b = k - k0;  // the chunk's buffers
    // pairs.h's preamble, over the list's flat pair arrays (own/nbr) instead
    // of its rows: a loop GCC vectorises
    const double dx = wrapDx(x[i] - x[j], Lx, halfLx);
    const double dy = y[i] - y[j];
    const double ai = rad[i], aj = rad[j];
    const double cut = ai + aj;
    const double r2 = dx * dx + dy * dy;
    const bool touching = r2 < cut * cut;
    const double xi_old = Friction ? hist[k] : 0.0;
    const PairEval e = evaluatePair<Friction>(c, dt, dx, dy, r2, cut, vx[i] - vx[j], vy[i] - vy[j], ai, aj,
                                              w[i], w[j], xi_old);
    pfx[b] = touching ? e.Fx : 0.0;
    pfy[b] = touching ? e.Fy : 0.0;
    pov[b] = touching ? e.delta : -1.0;
    if constexpr (Friction) {
      pft[b] = touching ? e.pf.ft : 0.0;
      hist[k] = touching ? e.pf.xi : 0.0;  // separatePair releases the spring
    }
    if constexpr (Ledger) {
      // ledgerPair's and separatePair's shares (contact.h), kept per pair
      // and chosen by selects
      const double lost = Friction ? tangentialLoss(c, dt, e, xi_old) : 0.0;
      const double sep = Friction ? releasedSpringEnergy(c, xi_old) : 0.0;
      pdn[b] = touching ? e.pf.p_n * dt : 0.0;
      pdt[b] = touching && !e.pf.sliding ? lost : 0.0;
      pds[b] = touching ? (e.pf.sliding ? lost : 0.0) : sep;
    }
    if constexpr (Record) {
      // the record's geometry (contact_record.h) per lane, from the law's
      // own unit normal; read by the sum pass for the pairs in contact only
      prx[b] = dx;
      pry[b] = dy;
      contactPoint(x[i], y[i], ai, e.nx, e.ny, Lx, pcx[b], pcy[b]);
    }
  }
}

// The eight variants (friction, ledger, recording), each compiled three
// times (simd_clones.h; target_clones does not apply to templates, hence
// one named function a variant); one list for the definitions and the
// dispatch.
#define GD_LAW_VARIANTS(X) \
  X(true, true, false)     \
  X(true, false, false)    \
  X(false, true, false)    \
  X(false, false, false)   \
  X(true, true, true)      \
  X(true, false, true)     \
  X(false, true, true)     \
  X(false, false, true)

#define GD_LAW_PASS(F, L, R)                                                                              \
  GD_SIMD_CLONES void lawPass_##F##_##L##_##R(int k0, int k1, const LawArrays& a, const ContactParams& c, \
                                              double dt, double Lx) {                                     \
    lawPassOf<F, L, R>(k0, k1, a.own, a.nbr, a.x, a.y, a.rad, a.vx, a.vy, a.w, a.hist, a.fx, a.fy, a.ft,  \
                       a.ov, a.dn, a.dt, a.ds, a.rx, a.ry, a.cx, a.cy, c, dt, Lx);                        \
  }
GD_LAW_VARIANTS(GD_LAW_PASS)
#undef GD_LAW_PASS

template <bool Friction, bool Ledger, bool Record>
void lawPass(int k0, int k1, const LawArrays& a, const ContactParams& c, double dt, double Lx) {
#define GD_PICK(F, L, R) \
  if constexpr (Friction == F && Ledger == L && Record == R) lawPass_##F##_##L##_##R(k0, k1, a, c, dt, Lx);
  GD_LAW_VARIANTS(GD_PICK)
#undef GD_PICK
}
#undef GD_LAW_VARIANTS

}  // namespace

// The owner of each listed pair, after each list rebuild.
void Engine::ensureVectorBuffers() {
  if (vec_for_rebuild_ == nl_.rebuilds() && vown_.size() == nl_.nbr.size()) return;
  vec_for_rebuild_ = nl_.rebuilds();
  const size_t np = nl_.nbr.size();
  const int n = s_.size();
  vown_.resize(np);
  for (int i = 0; i < n; ++i)
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) vown_[k] = i;
  // a chunk holds kChunkPairs pairs, or the longest row (the intruder's)
  int longest = 0;
  for (int i = 0; i < n; ++i) longest = std::max(longest, nl_.start[i + 1] - nl_.start[i]);
  vchunk_ = std::max(kChunkPairs, longest);
  if (vbuf_.size() < 11 * static_cast<size_t>(vchunk_)) vbuf_.resize(11 * static_cast<size_t>(vchunk_));
}

template <bool Friction, bool Ledger, bool Record>
void Engine::forcesVector() {
  ensureVectorBuffers();
  // recording: room for every listed pair and one more (each pair's record
  // is written before the count says whether it stays); cut to the
  // contacts at the end (no reallocation once it has grown to the list)
  if constexpr (Record) contacts_.resize(nl_.nbr.size() + 1);
  ContactRecord* __restrict rec = Record ? contacts_.data() : nullptr;
  size_t nrec = 0;
  State& s = s_;
  const int n = s.size();
  double* b = vbuf_.data();
  const int C = vchunk_;
  const LawArrays a{vown_.data(), nl_.nbr.data(), s.x.data(),  s.y.data(),         s.radius.data(),
                    s.vpx.data(), s.vpy.data(),   s.wp.data(), nl_.history.data(), b,
                    b + C,        b + 2 * C,      b + 3 * C,   b + 4 * C,          b + 5 * C,
                    b + 6 * C,    b + 7 * C,      b + 8 * C,   b + 9 * C,          b + 10 * C};
  double* __restrict fx = s.fx.data();
  double* __restrict fy = s.fy.data();
  double* __restrict tq = s.tq.data();
  const double* __restrict rad = s.radius.data();
  const int32_t* __restrict start = nl_.start.data();
  const int32_t* __restrict nbr = nl_.nbr.data();
  const double* __restrict pfx = a.fx;
  const double* __restrict pfy = a.fy;
  const double* __restrict pft = a.ft;
  const double* __restrict pov = a.ov;
  const double* __restrict pdn = a.dn;
  const double* __restrict pdt = a.dt;
  const double* __restrict pds = a.ds;
  const double* __restrict prx = a.rx;
  const double* __restrict pry = a.ry;
  const double* __restrict pcx = a.cx;
  const double* __restrict pcy = a.cy;
  std::memset(fx, 0, sizeof(double) * n);
  std::memset(fy, 0, sizeof(double) * n);
  std::memset(tq, 0, sizeof(double) * n);
  double max_ov = 0, d_n = 0, d_t = 0, d_s = 0;
  double t_n = 0, t_t = 0, t_s = 0;
  // Chunks of whole rows with at most C pairs (C: kChunkPairs, or the
  // longest row): the law pass's buffers stay in the L1/L2 cache between the
  // two passes (at N = 2e5 whole-list buffers would stream 16 MB a step).
  for (int r0 = 0; r0 < n;) {
    const int k0 = start[r0];
    int r1 = r0 + 1;
    while (r1 < n && start[r1 + 1] - k0 <= C) ++r1;
    const int k1 = start[r1];
    lawPass<Friction, Ledger, Record>(k0, k1, a, cp_, dt_, s.Lx);
    for (int i = r0; i < r1; ++i) {
      const double ai = rad[i];
      double fxi = 0, fyi = 0, tqi = 0;
      for (int k = start[i], ke = start[i + 1]; k < ke; ++k) {
        const int j = nbr[k], q = k - k0;
        const double Fx = pfx[q], Fy = pfy[q];
        if constexpr (Record) {
          // the serial kernel's record, in its order, its geometry from the
          // law pass (contactPoint, as contactRecord has it): written for
          // every pair and kept (the count advanced) for those in contact,
          // with no branch (in contact or not is a coin toss per pair)
          rec[nrec] = {i, j, Fx, Fy, prx[q], pry[q], pcx[q], pcy[q]};
          nrec += pov[q] >= 0.0;
        }
        max_ov = std::max(max_ov, pov[q]);
        fxi += Fx;
        fyi += Fy;
        fx[j] -= Fx;
        fy[j] -= Fy;
        if constexpr (Friction) {
          const double ft = pft[q];
          tqi -= ai * ft;
          tq[j] -= rad[j] * ft;
        }
        if constexpr (Ledger) {
          d_n += pdn[q];
          d_t += pdt[q];
          d_s += pds[q];
        }
      }
      fx[i] += fxi;
      fy[i] += fyi;
      tq[i] += tqi;
      if constexpr (Ledger) {
        if ((i + 1) % kBlock == 0 || i == n - 1) {
          t_n += d_n;
          t_t += d_t;
          t_s += d_s;
          d_n = d_t = d_s = 0;
        }
      }
    }
    r0 = r1;
  }
  if constexpr (Record) contacts_.resize(nrec);
  finishForces(max_ov);
  if constexpr (Ledger) {
    ledger_.dissipated_normal += t_n;
    ledger_.dissipated_tangential += t_t;
    ledger_.dissipated_sliding += t_s;
  }
}

template void Engine::forcesVector<true, true, false>();
template void Engine::forcesVector<true, false, false>();
template void Engine::forcesVector<false, true, false>();
template void Engine::forcesVector<false, false, false>();
template void Engine::forcesVector<true, true, true>();
template void Engine::forcesVector<true, false, true>();
template void Engine::forcesVector<false, true, true>();
template void Engine::forcesVector<false, false, true>();

}  // namespace granular_drag
