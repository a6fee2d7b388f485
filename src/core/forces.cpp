// The force phase: the contact law (contact.h) over every pair of the list
// (pairs.h), then the overlap guard, the load cell, the drag and the
// external forces (finishForces).
//
// The kernels, chosen once per scene (forcesVector, the default serial
// path for beds up to 65536 particles, is in forces_vector.cpp):
//   forcesSerial    threads = 1, no sleeping, above 65536 particles: the half list
//                   writes the reaction -F straight into fx[j].
//   forcesSlabs     compute.threads > 1, no sleeping: one slab of rows per
//                   thread, only the pairs across slab edges buffered
//                   (forces_slabs.cpp); a recording step runs forcesSerial.
//   forcesBuffered  sleep.enabled: per-pair buffer and gather ("The
//                   buffered kernel" below).
// Both are templates over Friction (mu > 0) and Ledger (energy ledger on):
// a frictionless pair skips the tangential spring, and the ledger's few
// flops per contact cost nothing when off.  The serial kernel is also a
// template over Record: a run-time record check in its pair loop (a
// push_back the compiler must assume may touch anything) cost 12 % more
// instructions in the kernel (callgrind, N = 2000: 2.68e9 against 2.38e9
// with the check compiled out).  The buffered kernel records after its
// loop, and sleeping is a run-time switch checked once per row and pair
// there.  16 instantiations (was 24 with mixed precision and sleep axes).
#include <algorithm>
#include <cmath>
#include <cstring>
#include <type_traits>

#include "granular_drag/core/contact_record.h"
#include "granular_drag/core/engine.h"
#include "granular_drag/core/pairs.h"
#include "switches.h"

namespace granular_drag {

void Engine::computeForces(bool record) {
  withSwitches(friction_on_, ledger_on_, [&](auto friction, auto ledger) {
    constexpr bool F = decltype(friction)::value, L = decltype(ledger)::value;
    if (slabs_ && record)
      forcesSerial<F, L, true>();  // a recording step: one core, the same bits
    else if (slabs_)
      forcesSlabs<F, L>();
    else if (buffered_)
      forcesBuffered<F, L>(record);
    else if (kernel_ == Kernel::Vector || (kernel_ == Kernel::Auto && s_.size() <= kVectorMaxParticles))
      record ? forcesVector<F, L, true>() : forcesVector<F, L, false>();  // forces_vector.cpp: the same bits
    else if (record)
      forcesSerial<F, L, true>();
    else
      forcesSerial<F, L, false>();
  });
}

// After either kernel: overlap bookkeeping and guard, the load cell, drive
// and external forces.
void Engine::finishForces(double max_ov) {
  State& s = s_;
  max_overlap_seen_ = std::max(max_overlap_seen_, max_ov);
  if (max_ov > scene_.health.max_overlap) checkOverlap(max_ov);  // health.cpp
  intruder_cfx_ = s.fx[0];
  intruder_cfy_ = s.fy[0];
  intruder_ctq_ = s.tq[0];
  if (mode_ == DriveMode::Force) s.fx[0] += drag_force_;
  for (const External& ex : external_) {
    s.fx[ex.i] += ex.fx;
    s.fy[ex.i] += ex.fy;
  }
}

// ---------------------------------------------------------------- the serial kernel

template <bool Friction, bool Ledger, bool Record>
void Engine::forcesSerial() {
  State& s = s_;
  const int n = s.size();
  const double Lx = s.Lx;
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
  std::memset(fx, 0, sizeof(double) * n);
  std::memset(fy, 0, sizeof(double) * n);
  std::memset(tq, 0, sizeof(double) * n);
  if constexpr (Record) contacts_.clear();
  double max_ov = 0, d_n = 0, d_t = 0, d_s = 0;
  double t_n = 0, t_t = 0, t_s = 0;
  const PairView pairs(s, nl_);

  for (int i = 0; i < n; ++i) {
    const double vxi = vx[i], vyi = vy[i], wi = w[i], ai = rad[i];
    double fxi = 0, fyi = 0, tqi = 0;
    forEachPairInRow(pairs, i, [&](const ListPair& p) {
      const int j = p.j, k = p.k;
      if (!p.touching()) {
        separatePair<Friction, Ledger>(c, hist[k], d_s);
        return;
      }
      const double aj = rad[j];
      const PairEval e = evaluatePair<Friction>(c, dt, p.dx, p.dy, p.r2, p.cut, vxi - vx[j], vyi - vy[j], ai,
                                                aj, wi, w[j], Friction ? hist[k] : 0.0);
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
      if constexpr (Record)
        contacts_.push_back(contactRecord(p, e.nx, e.ny, e.Fx, e.Fy, s.x[i], s.y[i], ai, Lx));
    });
    fx[i] += fxi;
    fy[i] += fyi;
    tq[i] += tqi;
    if constexpr (Ledger) {
      // per-block partial sums, as the buffered kernel does (same ledger bits)
      if ((i + 1) % kBlock == 0 || i == n - 1) {
        t_n += d_n;
        t_t += d_t;
        t_s += d_s;
        d_n = d_t = d_s = 0;
      }
    }
  }

  finishForces(max_ov);
  if constexpr (Ledger) {
    ledger_.dissipated_normal += t_n;
    ledger_.dissipated_tangential += t_t;
    ledger_.dissipated_sliding += t_s;
  }
}

// ---------------------------------------------------------------- the buffered kernel
//
// Used when sleep.enabled (and was, before the slab kernel, for
// compute.threads > 1).  The half list writes the
// reaction -F to fx[j] of another row, so rows cannot simply be shared out.
// Instead:
//   1. rows (in fixed blocks of kBlock) in parallel: each pair k = (i, j)
//      stores its force on i (pfx, pfy) and F_t (pft) in a per-pair buffer;
//      the row's own sum goes to fx[i] (only row i writes fx[i] here);
//   2. gather, particles in parallel: fx[j] = (0 - sum of -F over the pairs
//      with nbr[k] == j, in row order) + fx[j], through a reverse index
//      built once per list rebuild.
// These are the serial loop's own operations in its own order (the serial
// loop adds -F to fx[j] row by row, then its own row sum), so the result is
// bitwise the serial one for every thread count; the ledger partials are
// summed per block, the blocks in order, in both kernels.
//
// Sleeping (sleep.enabled, sleep.cpp) reuses the buffer: a pair of two
// sleeping particles (walls count as asleep) is not evaluated, its stored
// force is reused (it cannot change while both are frozen), and a sleeping
// particle all of whose list neighbours sleep ("quiet") is skipped
// altogether, its fx, fy, tq kept from the last evaluation.  A list
// rebuild moves the stored forces to the new pair indices
// (NeighborList::carriedFrom, as the history moves), so a frozen pair keeps
// its force through it.  On the step after a rebuild the active rows are
// visited as on any step, and so are both ends of each frozen pair new to
// the list (a grain that moved in and fell asleep since the rebuild
// before), whose force is evaluated.  Before issue 12 a rebuild
// re-evaluated every frozen pair, which dropped their dashpot parts at
// times the skin chose.  The rows and the
// gather visit the active list (sleep.cpp, "The active set": the particles
// not quiet), block by block, so a quiet row costs nothing at all; the
// block partials are those of the loop over every row.
bool Engine::ensurePairBuffers() {
  if (pairs_for_rebuild_ == nl_.rebuilds() && pfx_.size() == nl_.nbr.size()) return false;
  // Sleeping: a frozen pair's stored force stands across list rebuilds
  // (sleep.cpp), so the buffers follow the list as the history does, from
  // the old list's buffers when they are this list's predecessor's.
  const std::vector<int32_t>& from = nl_.carriedFrom();
  const size_t np = nl_.nbr.size();
  carried_ = sleep_on_ && pairs_for_rebuild_ == nl_.rebuilds() - 1 && from.size() == np;
  pairs_for_rebuild_ = nl_.rebuilds();
  const int n = s_.size();
  if (carried_) {
    const size_t np_old = pfx_.size();
    for (std::vector<double>* v : {&pfx_, &pfy_, &pft_}) {
      carry_scratch_.resize(np);
      const double* old = v->data();
      for (size_t k = 0; k < np; ++k) {
        const int32_t a = from[k];
        carry_scratch_[k] = a >= 0 && static_cast<size_t>(a) < np_old ? old[a] : 0.0;
      }
      v->swap(carry_scratch_);
    }
  } else {
    pfx_.resize(np);
    pfy_.resize(np);
    pft_.resize(np);
  }
  rstart_.assign(n + 1, 0);
  const int32_t* nbr = nl_.nbr.data();
  for (size_t k = 0; k < np; ++k) ++rstart_[nbr[k] + 1];
  for (int j = 0; j < n; ++j) rstart_[j + 1] += rstart_[j];
  rpair_.resize(np);
  for (size_t k = 0; k < np; ++k) rpair_[rstart_[nbr[k]]++] = static_cast<int32_t>(k);
  for (int j = n; j > 0; --j) rstart_[j] = rstart_[j - 1];
  rstart_[0] = 0;
  if (sleep_on_) {
    active_full_ = true;  // the counts below are new: rescan the active set
    awake_nbrs_.assign(n, 0);
    const int32_t* st = nl_.start.data();
    const uint8_t* sl = asleep_.data();
    int32_t* an = awake_nbrs_.data();
    for (int i = 0; i < n; ++i)
      for (int k = st[i], ke = st[i + 1]; k < ke; ++k) {
        const int j = nbr[k];
        an[i] += sl[j] == 0;
        an[j] += sl[i] == 0;
      }
  }
  return true;
}

template <bool Friction, bool Ledger>
void Engine::forcesBuffered(bool record) {
  const bool fresh = ensurePairBuffers();
  const bool sleep = sleep_on_;
  // After a rebuild that carried the stored forces, a frozen pair listed
  // before keeps its force and a new one is evaluated: the rows that can
  // change are the active ones and the two ends of each new frozen pair
  // (a row that only lost pairs lost pairs out of reach, whose force was 0).
  const int32_t* __restrict carried = fresh && carried_ ? nl_.carriedFrom().data() : nullptr;
  const bool skip = sleep && (!fresh || carried);
  forces_fresh_ = !skip;  // wakePass: every row's force may have changed
  if (skip) refreshActive();
  if (carried) activateNewFrozenPairs();  // sleep.cpp
  const int32_t* __restrict act = skip ? active_.data() : nullptr;
  const int32_t* __restrict ablk = skip ? active_blk_.data() : nullptr;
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
  double* __restrict pfx = pfx_.data();
  double* __restrict pfy = pfy_.data();
  double* __restrict pft = pft_.data();
  const int32_t* __restrict rstart = rstart_.data();
  const int32_t* __restrict rpair = rpair_.data();
  const uint8_t* __restrict sl = sleep ? asleep_.data() : nullptr;
  const int nb = (n + kBlock - 1) / kBlock;
  if (static_cast<int>(blk_.size()) < 3 * nb) blk_.resize(3 * nb);
  double* __restrict blk = blk_.data();
  double max_ov = 0;
  const PairView pairs(s, nl_);

  // the region's body, its worksharing loops orphaned: with one thread it
  // runs outside any parallel region, so no team is started and left (a
  // futex wake each time: integrate.cpp's kick), only libgomp's loop
  // scheduler is called
  auto region = [&]() {
#pragma omp for schedule(dynamic, 1) reduction(max : max_ov)
    for (int b = 0; b < nb; ++b) {
      double d_n = 0, d_t = 0, d_s = 0;
      auto row = [&](int i) {
        const bool si = sleep && sl[i] != 0;
        const double ai = rad[i];
        const double vxi = vx[i], vyi = vy[i], wi = w[i];
        double fxi = 0, fyi = 0, tqi = 0;
        // both frozen: the stored force stands, no geometry needed
        auto frozen = [&](int j, int k) {
          if (!(skip && si && sl[j] && (!carried || carried[k] >= 0))) return false;
          fxi += pfx[k];
          fyi += pfy[k];
          if constexpr (Friction) tqi -= ai * pft[k];
          return true;
        };
        forEachPairInRow(pairs, i, frozen, [&](const ListPair& p) {
          const int j = p.j, k = p.k;
          if (!p.touching()) {
            separatePair<Friction, Ledger>(c, hist[k], d_s);
            pfx[k] = 0.0;
            pfy[k] = 0.0;
            pft[k] = 0.0;
            return;
          }
          const PairEval e = evaluatePair<Friction>(c, dt, p.dx, p.dy, p.r2, p.cut, vxi - vx[j], vyi - vy[j],
                                                    ai, rad[j], wi, w[j], Friction ? hist[k] : 0.0);
          max_ov = std::max(max_ov, e.delta);
          fxi += e.Fx;
          fyi += e.Fy;
          pfx[k] = e.Fx;
          pfy[k] = e.Fy;
          pft[k] = e.pf.ft;
          if constexpr (Friction) {
            hist[k] = e.pf.xi;
            tqi -= ai * e.pf.ft;
          }
          if constexpr (Ledger) ledgerPair<Friction>(c, dt, e, d_n, d_t, d_s);
        });
        fx[i] = fxi;
        fy[i] = fyi;
        tq[i] = tqi;
      };
      if (act) {  // the active rows (the quiet ones' fx[i] etc. stand)
        for (int r = ablk[b], re = ablk[b + 1]; r < re; ++r) row(act[r]);
      } else {
        const int i0 = b * kBlock, i1 = std::min(n, i0 + kBlock);
        for (int i = i0; i < i1; ++i) row(i);
      }
      blk[3 * b] = d_n;
      blk[3 * b + 1] = d_t;
      blk[3 * b + 2] = d_s;
    }
    // (implicit barrier) gather the reactions
    auto gather = [&](int j) {
      const double aj = rad[j];
      double ax = 0, ay = 0, at = 0;
      for (int r = rstart[j], re = rstart[j + 1]; r < re; ++r) {
        const int k = rpair[r];
        ax -= pfx[k];
        ay -= pfy[k];
        if constexpr (Friction) at -= aj * pft[k];
      }
      fx[j] = ax + fx[j];
      fy[j] = ay + fy[j];
      if constexpr (Friction) tq[j] = at + tq[j];
    };
    if (act) {
      const int m = static_cast<int>(active_.size());
#pragma omp for schedule(static)
      for (int r = 0; r < m; ++r) gather(act[r]);
    } else {
#pragma omp for schedule(static)
      for (int j = 0; j < n; ++j) gather(j);
    }
  };
  if (nt_run_ > 1) {
#pragma omp parallel num_threads(nt_run_)
    region();
  } else {
    region();
  }

  finishForces(max_ov);
  if constexpr (Ledger) {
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
  if (record) {
    // the same records, in the same order, as the serial kernel
    contacts_.clear();
    forEachContact(pairs, [&](const ListPair& p) {
      const double inv_r = 1.0 / std::sqrt(p.r2);
      contacts_.push_back(contactRecord(p, p.dx * inv_r, p.dy * inv_r, pfx[p.k], pfy[p.k], s.x[p.i], s.y[p.i],
                                        rad[p.i], s.Lx));
    });
  }
}

}  // namespace granular_drag
