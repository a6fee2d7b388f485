// The time step.  Velocity Verlet (kick-drift-kick), with two DEM-specific
// details:
//
// 1. Velocity-dependent forces (the dashpots) need v at the force time
//    t + dt, which Verlet does not have yet.  LAMMPS uses v(t + dt/2), an
//    O(dt) lag.  Here the dashpots use the prediction
//        v_pred(t + dt) = 2 v(t + dt/2) - v(t)  ( = v(t) + dt a(t) )
//    which is O(dt^2) accurate and costs one fused multiply-add per particle.
// 2. Bottom friction acts inside each half kick as an impulse cap
//    (bottom.h): no chatter, exact stop, exact static friction.
//
// Energy ledger (when enabled): work by the drive and every dissipation
// channel are accumulated per step from the same quantities the integrator
// uses, so the balance residual measures the integration error alone.
#include "granular_drag/core/engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "granular_drag/core/bottom.h"
#include "granular_drag/core/packing.h"

#ifdef _OPENMP
#include <omp.h>
#endif

namespace granular_drag {

namespace {
using Clock = std::chrono::steady_clock;
// Fixed blocks of rows / particles: the unit of parallel work and of the
// ledger's partial sums, so that neither depends on the thread count.
constexpr int kBlock = 256;
inline double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

double EnergyLedger::residual() const {
  return (kinetic + elastic - initial) - work_in +
         (dissipated_normal + dissipated_tangential + dissipated_sliding + dissipated_bottom + dissipated_sleep);
}

double EnergyLedger::relativeResidual() const {
  double scale = std::max({std::fabs(work_in),
                           dissipated_normal + dissipated_tangential + dissipated_sliding + dissipated_bottom +
                               dissipated_sleep,
                           initial, 1e-300});
  return residual() / scale;
}

Engine::Engine(Scene scene) : scene_(std::move(scene)) {
  configureFromScene();
  preparePacking(scene_, scene_.seed, s_);
  rebuildAfterEdit();
}

Engine::Engine(Scene scene, State state, FromState) : scene_(std::move(scene)), s_(std::move(state)) {
  configureFromScene();
}

void Engine::configureFromScene() {
  scene_.derive();
  dt_ = scene_.derived.dt;
  cp_ = {scene_.contact.kn, scene_.contact.kt, scene_.derived.eta_n, scene_.derived.eta_t,
         scene_.contact.mu};
  friction_on_ = scene_.contact.mu > 0;
  mode_ = scene_.drive.mode;
  drag_force_ = scene_.drag_force;
  drive_velocity_ = scene_.drive.velocity;
#ifdef _OPENMP
  nt_ = scene_.compute.threads;
#else
  nt_ = 1;  // built without OpenMP: the serial loops (same results)
#endif
  sleep_on_ = scene_.sleep.enabled;
  buffered_ = nt_ > 1 || sleep_on_;
  mixed_ = scene_.compute.mixed_precision;  // validated: serial kernel only
  nl_.setThreads(nt_);
}

void Engine::reset(uint64_t seed) {
  const double t = s_.time;
  const uint64_t st = s_.step;
  preparePacking(scene_, seed, s_);
  s_.time = t;  // ROS time stays monotonic across a reset
  s_.step = st;
  s_.intruder_angle = 0;  // a new packing: the intruder starts unturned
  ledger_ = EnergyLedger{};
  max_overlap_seen_ = 0;
  failure_.reset();
  rebuildAfterEdit();
}

void Engine::rebuildAfterEdit() {
  const double dmax = std::max({scene_.derived.d_small, scene_.derived.d_large, scene_.walls.diameter});
  nl_.configure(scene_.neighbor.skin, dmax, s_);
  nl_.update(s_, true);
  initSleep();
  for (int i = 0; i < s_.size(); ++i) {
    s_.vpx[i] = s_.vx[i];
    s_.vpy[i] = s_.vy[i];
    s_.wp[i] = s_.w[i];
  }
  applyDriveConstraint();
  if (mixed_) refreshPacked();
  dispatchForces(false);
  ledger_.initial = kineticEnergy() + elasticEnergy();
}


void Engine::setExternalForce(int i, double fx, double fy) {
  for (auto& x : external_)
    if (x.i == i) {
      x.fx = fx;
      x.fy = fy;
      return;
    }
  external_.push_back({i, fx, fy});
}

void Engine::command(DriveMode mode, double value) {
  if (mode == DriveMode::Force) drag_force_ = value;
  if (mode == DriveMode::Velocity) drive_velocity_ = value;
  if (mode == mode_ && mode != DriveMode::Velocity) return;  // nothing imposed changes
  // A switch that changes the intruder's velocity is work done by the drive.
  const double ke0 = 0.5 * s_.mass[0] * (s_.vx[0] * s_.vx[0] + s_.vy[0] * s_.vy[0]) +
                     0.5 * s_.w[0] * s_.w[0] / s_.inv_inertia[0];
  mode_ = mode;
  applyDriveConstraint();
  const double ke1 = 0.5 * s_.mass[0] * (s_.vx[0] * s_.vx[0] + s_.vy[0] * s_.vy[0]) +
                     0.5 * s_.w[0] * s_.w[0] / s_.inv_inertia[0];
  ledger_.work_in += ke1 - ke0;
}

void Engine::applyDriveConstraint() {
  if (mode_ == DriveMode::Force) return;
  const double v = mode_ == DriveMode::Velocity ? drive_velocity_ : 0.0;
  s_.vx[0] = s_.vpx[0] = v;
  s_.vy[0] = s_.vpy[0] = 0.0;
  s_.w[0] = s_.wp[0] = 0.0;
}

void Engine::enableLedger(bool on) {
  if (on && !ledger_on_) {
    ledger_ = EnergyLedger{};
    ledger_.initial = kineticEnergy() + elasticEnergy();
  }
  ledger_on_ = on;
}

// ---------------------------------------------------------------- kicks

// Half kick of the mobile grains with bottom friction; the intruder per mode.
// The grains are taken in fixed blocks of kBlock particles; the bottom
// dissipation is summed per block and the blocks in order, so the ledger is
// the same for every thread count.  Sleeping grains are skipped.
void Engine::kick() {
  State& s = s_;
  const double h = 0.5 * dt_;
  const double J = scene_.bottom.mu_b * scene_.bottom.g * h;
  const bool mass_weighted = scene_.bottom.mass_weighted;
  const int n1 = s.mobileEnd();
  if (mode_ == DriveMode::Force) {
    s.vx[0] += h * s.fx[0] * s.inv_mass[0];
    s.vy[0] += h * s.fy[0] * s.inv_mass[0];
    s.w[0] += h * s.tq[0] * s.inv_inertia[0];
  } else {
    applyDriveConstraint();
  }
  // NaN and inf propagate through a sum: one add per particle checks all.
  double checksum = s.vx[0] + s.vy[0] + s.w[0];
  const int nb = (n1 - 1 + kBlock - 1) / kBlock;
  if (static_cast<int>(blk_.size()) < nb) blk_.resize(nb);
  double* __restrict blk = blk_.data();
  double* __restrict vxa = s.vx.data();
  double* __restrict vya = s.vy.data();
  double* __restrict wa = s.w.data();
  const double* __restrict fxa = s.fx.data();
  const double* __restrict fya = s.fy.data();
  const double* __restrict tqa = s.tq.data();
  const double* __restrict im = s.inv_mass.data();
  const double* __restrict ii = s.inv_inertia.data();
  const double* __restrict ma = s.mass.data();
  const uint8_t* sl = sleep_on_ ? asleep_.data() : nullptr;
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static) reduction(+ : checksum)
  for (int b = 0; b < nb; ++b) {
    const int i0 = 1 + b * kBlock, i1 = std::min(n1, i0 + kBlock);
    double diss = 0;
    for (int i = i0; i < i1; ++i) {
      if (sl && sl[i]) continue;
      double vx = vxa[i] + h * fxa[i] * im[i];
      double vy = vya[i] + h * fya[i] * im[i];
      // mass-weighted friction removes the same speed from every grain;
      // the per-grain force (bottom.mass_weighted = false) removes J m_s/m_i
      diss += bottomFrictionKick(vx, vy, mass_weighted ? J : J * im[i], ma[i]);
      vxa[i] = vx;
      vya[i] = vy;
      wa[i] += h * tqa[i] * ii[i];
      checksum += vx + vy + wa[i];
    }
    blk[b] = diss;
  }
  if (ledger_on_) {
    double diss = 0;
    for (int b = 0; b < nb; ++b) diss += blk[b];
    ledger_.dissipated_bottom += diss;
  }
  if (!std::isfinite(checksum)) checkFinite(checksum);
}

// ---------------------------------------------------------------- forces

namespace {

// One pair in contact (r2 < cut^2): unit normal, overlap, relative normal
// and slip velocities, and the contact law (contact.h).  The serial and the
// buffered kernels both call this, so every pair is evaluated with the same
// operations in the same order (bitwise the same forces).  The geometry (r,
// the normal, the overlap) is always double; R is the arithmetic of the
// rest (float under compute.mixed_precision).
template <typename R>
struct PairEvalT {
  R nx, ny, delta, v_t, xi_old, Fx, Fy;
  PairForceT<R> pf;
};
using PairEval = PairEvalT<double>;

template <bool Friction, typename R = double>
inline PairEvalT<R> evaluatePair(const ContactParamsT<R>& c, R dt, double dx, double dy, double r2, double cut,
                                 R dvx, R dvy, R ai, R aj, R wi, R wj, R xi_old) {
  PairEvalT<R> e;
  const double r = std::sqrt(r2);
  const double inv_r = 1.0 / r;
  e.nx = static_cast<R>(dx * inv_r);
  e.ny = static_cast<R>(dy * inv_r);
  e.delta = static_cast<R>(cut - r);
  const R v_n = dvx * e.nx + dvy * e.ny;
  // t = (-ny, nx); slip of i's contact point relative to j's
  e.v_t = -dvx * e.ny + dvy * e.nx - (ai * wi + aj * wj);
  e.xi_old = xi_old;
  e.pf = contactForce<Friction, R>(c, e.delta, v_n, e.v_t, xi_old, dt);
  e.Fx = e.pf.fn * e.nx - e.pf.ft * e.ny;
  e.Fy = e.pf.fn * e.ny + e.pf.ft * e.nx;
  return e;
}

// The ledger's share of one pair: the normal dashpot, and the tangential
// energy lost this step (work taken from the motion minus what the spring
// stored), booked as sliding or as tangential dashpot.  Summed in double.
template <bool Friction, typename R = double>
inline void ledgerPair(const ContactParamsT<R>& c, R dt, const PairEvalT<R>& e, double& d_n, double& d_t,
                       double& d_s) {
  d_n += static_cast<double>(e.pf.p_n * dt);
  if constexpr (Friction) {
    const double lost =
        static_cast<double>(-e.pf.ft * e.v_t * dt - R(0.5) * c.kt * (e.pf.xi * e.pf.xi - e.xi_old * e.xi_old));
    if (e.pf.sliding) d_s += lost;
    else d_t += lost;
  }
}

}  // namespace

// After either kernel: overlap bookkeeping and guard, the load cell, drive
// and external forces.
void Engine::finishForces(double max_ov) {
  State& s = s_;
  max_overlap_seen_ = std::max(max_overlap_seen_, max_ov);
  if (max_ov > scene_.health.max_overlap) checkOverlap(max_ov);
  intruder_cfx_ = s.fx[0];
  intruder_cfy_ = s.fy[0];
  intruder_ctq_ = s.tq[0];
  if (mode_ == DriveMode::Force) s.fx[0] += drag_force_;
  for (const External& ex : external_) {
    s.fx[ex.i] += ex.fx;
    s.fy[ex.i] += ex.fy;
  }
}

// ---------------------------------------------------------------- mixed precision
//
// compute.mixed_precision (default off; docs/PERFORMANCE.md measures it):
// the contact loop reads, for every pair, particle j's position, predicted
// velocity, spin and radius.  Positions stay double (a float position 50 d
// from the origin is good to 3e-6 d, a tenth of a typical overlap), and so
// does the geometry of the pair (r, the normal, the overlap); the velocity,
// spin and radius of j come from one packed float record (16 B in one cache
// line instead of 32 B from four arrays), and the dashpots, the tangential
// spring and the Coulomb cap are evaluated in float.  Integration, forces on
// the particles, the history and the ledger stay double.  The radius is used
// rounded to float in the pair (a fixed relative change of < 6e-8).  Serial
// kernel only (scene validation refuses it with threads > 1 or sleeping).
void Engine::refreshPacked() {
  const State& s = s_;
  const int n = s.size();
  jf_.resize(n);
  for (int i = 0; i < n; ++i) refreshPacked(i);
}

template <bool Friction, bool Ledger, bool Record, bool Mixed>
void Engine::computeForces() {
  using R = std::conditional_t<Mixed, float, double>;
  State& s = s_;
  const int n = s.size();
  const double Lx = s.Lx;
  const ContactParamsT<R> c{static_cast<R>(cp_.kn), static_cast<R>(cp_.kt), static_cast<R>(cp_.eta_n),
                            static_cast<R>(cp_.eta_t), static_cast<R>(cp_.mu)};
  const R dt = static_cast<R>(dt_);
  double* __restrict fx = s.fx.data();
  double* __restrict fy = s.fy.data();
  double* __restrict tq = s.tq.data();
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict vx = s.vpx.data();
  const double* __restrict vy = s.vpy.data();
  const double* __restrict w = s.wp.data();
  const double* __restrict rad = s.radius.data();
  if constexpr (Mixed) {
    if (static_cast<int>(jf_.size()) != n) refreshPacked();
    refreshPacked(0);  // the drive may have changed the intruder's velocity after the drift
  }
  const PackedJ* __restrict jf = jf_.data();
  // j's (and i's) velocity, spin and radius in the kernel's arithmetic
  auto get = [&](int j, R& vxj, R& vyj, R& wj, R& aj) {
    if constexpr (Mixed) {
      const PackedJ p = jf[j];
      vxj = p.vx;
      vyj = p.vy;
      wj = p.w;
      aj = p.a;
    } else {
      vxj = vx[j];
      vyj = vy[j];
      wj = w[j];
      aj = rad[j];
    }
  };
  const int32_t* __restrict start = nl_.start.data();
  const int32_t* __restrict nbr = nl_.nbr.data();
  double* __restrict hist = nl_.history.data();
  std::memset(fx, 0, sizeof(double) * n);
  std::memset(fy, 0, sizeof(double) * n);
  std::memset(tq, 0, sizeof(double) * n);
  if constexpr (Record) contacts_.clear();
  double max_ov = 0, d_n = 0, d_t = 0, d_s = 0;
  double t_n = 0, t_t = 0, t_s = 0;

  for (int i = 0; i < n; ++i) {
    const double xi = x[i], yi = y[i];
    R vxi, vyi, wi, ai;
    get(i, vxi, vyi, wi, ai);
    double fxi = 0, fyi = 0, tqi = 0;
    for (int k = start[i], ke = start[i + 1]; k < ke; ++k) {
      const int j = nbr[k];
      double dx = wrapDx(xi - x[j], Lx);
      const double dy = yi - y[j];
      R vxj, vyj, wj, aj;
      get(j, vxj, vyj, wj, aj);
      const double cut = static_cast<double>(ai) + static_cast<double>(aj);
      const double r2 = dx * dx + dy * dy;
      if (r2 >= cut * cut) {
        if constexpr (Friction) {
          if constexpr (Ledger) d_s += 0.5 * cp_.kt * hist[k] * hist[k];  // spring lost on separation
          hist[k] = 0.0;
        }
        continue;
      }
      const PairEvalT<R> e = evaluatePair<Friction, R>(c, dt, dx, dy, r2, cut, vxi - vxj, vyi - vyj, ai, aj, wi, wj,
                                                       Friction ? static_cast<R>(hist[k]) : R(0));
      max_ov = std::max(max_ov, static_cast<double>(e.delta));
      fxi += e.Fx;
      fyi += e.Fy;
      fx[j] -= e.Fx;
      fy[j] -= e.Fy;
      if constexpr (Friction) {
        hist[k] = e.pf.xi;
        tqi -= ai * e.pf.ft;
        tq[j] -= aj * e.pf.ft;
      }
      if constexpr (Ledger) ledgerPair<Friction, R>(c, dt, e, d_n, d_t, d_s);
      if constexpr (Record) {
        double cx = xi - static_cast<double>(ai) * e.nx;
        if (cx >= 0.5 * Lx) cx -= Lx;
        if (cx < -0.5 * Lx) cx += Lx;
        contacts_.push_back({i, j, e.Fx, e.Fy, dx, dy, cx, yi - static_cast<double>(ai) * e.ny});
      }
    }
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
// Used when compute.threads > 1 or sleep.enabled.  The half list writes the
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
// Sleeping (sleep.enabled) reuses the buffer: a pair of two sleeping
// particles (walls count as asleep) is not evaluated, its stored force is
// reused (it cannot change while both are frozen), and a sleeping particle
// all of whose list neighbours sleep ("quiet") is skipped altogether, its
// fx, fy, tq kept from the last evaluation.  On the step after a list
// rebuild every pair is evaluated afresh.
bool Engine::ensurePairBuffers() {
  if (pairs_for_rebuild_ == nl_.rebuilds() && pfx_.size() == nl_.nbr.size()) return false;
  pairs_for_rebuild_ = nl_.rebuilds();
  const int n = s_.size();
  const size_t np = nl_.nbr.size();
  pfx_.resize(np);
  pfy_.resize(np);
  pft_.resize(np);
  rstart_.assign(n + 1, 0);
  const int32_t* nbr = nl_.nbr.data();
  for (size_t k = 0; k < np; ++k) ++rstart_[nbr[k] + 1];
  for (int j = 0; j < n; ++j) rstart_[j + 1] += rstart_[j];
  rpair_.resize(np);
  for (size_t k = 0; k < np; ++k) rpair_[rstart_[nbr[k]]++] = static_cast<int32_t>(k);
  for (int j = n; j > 0; --j) rstart_[j] = rstart_[j - 1];
  rstart_[0] = 0;
  if (sleep_on_) {
    awake_nbrs_.assign(n, 0);
    for (int i = 0; i < n; ++i)
      for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
        const int j = nbr[k];
        if (!asleep_[j]) ++awake_nbrs_[i];
        if (!asleep_[i]) ++awake_nbrs_[j];
      }
  }
  return true;
}

template <bool Friction, bool Ledger, bool Sleep>
void Engine::computeForcesBuffered(bool record) {
  const bool fresh = ensurePairBuffers();
  const bool skip = Sleep && !fresh;
  State& s = s_;
  const int n = s.size();
  const double Lx = s.Lx;
  const ContactParams c = cp_;
  const double dt = dt_;
  double* __restrict fx = s.fx.data();
  double* __restrict fy = s.fy.data();
  double* __restrict tq = s.tq.data();
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict vx = s.vpx.data();
  const double* __restrict vy = s.vpy.data();
  const double* __restrict w = s.wp.data();
  const double* __restrict rad = s.radius.data();
  const int32_t* __restrict start = nl_.start.data();
  const int32_t* __restrict nbr = nl_.nbr.data();
  double* __restrict hist = nl_.history.data();
  double* __restrict pfx = pfx_.data();
  double* __restrict pfy = pfy_.data();
  double* __restrict pft = pft_.data();
  const int32_t* __restrict rstart = rstart_.data();
  const int32_t* __restrict rpair = rpair_.data();
  const uint8_t* __restrict sl = Sleep ? asleep_.data() : nullptr;
  const int32_t* __restrict anb = Sleep ? awake_nbrs_.data() : nullptr;
  const int nb = (n + kBlock - 1) / kBlock;
  if (static_cast<int>(blk_.size()) < 3 * nb) blk_.resize(3 * nb);
  double* __restrict blk = blk_.data();
  double max_ov = 0;

#pragma omp parallel num_threads(nt_) if (nt_ > 1)
  {
#pragma omp for schedule(dynamic, 1) reduction(max : max_ov)
    for (int b = 0; b < nb; ++b) {
      double d_n = 0, d_t = 0, d_s = 0;
      const int i0 = b * kBlock, i1 = std::min(n, i0 + kBlock);
      for (int i = i0; i < i1; ++i) {
        bool si = false;
        if constexpr (Sleep) {
          si = sl[i] != 0;
          if (skip && si && anb[i] == 0) continue;  // quiet: fx[i] etc. stand
        }
        const double xi = x[i], yi = y[i], ai = rad[i];
        const double vxi = vx[i], vyi = vy[i], wi = w[i];
        double fxi = 0, fyi = 0, tqi = 0;
        for (int k = start[i], ke = start[i + 1]; k < ke; ++k) {
          const int j = nbr[k];
          if constexpr (Sleep) {
            if (skip && si && sl[j]) {  // both frozen: the stored force stands
              fxi += pfx[k];
              fyi += pfy[k];
              if constexpr (Friction) tqi -= ai * pft[k];
              continue;
            }
          }
          double dx = wrapDx(xi - x[j], Lx);
          const double dy = yi - y[j];
          const double aj = rad[j];
          const double cut = ai + aj;
          const double r2 = dx * dx + dy * dy;
          if (r2 >= cut * cut) {
            if constexpr (Friction) {
              if constexpr (Ledger) d_s += 0.5 * c.kt * hist[k] * hist[k];
              hist[k] = 0.0;
            }
            pfx[k] = 0.0;
            pfy[k] = 0.0;
            pft[k] = 0.0;
            continue;
          }
          const PairEval e = evaluatePair<Friction>(c, dt, dx, dy, r2, cut, vxi - vx[j], vyi - vy[j], ai, aj, wi,
                                                    w[j], Friction ? hist[k] : 0.0);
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
        }
        fx[i] = fxi;
        fy[i] = fyi;
        tq[i] = tqi;
      }
      blk[3 * b] = d_n;
      blk[3 * b + 1] = d_t;
      blk[3 * b + 2] = d_s;
    }
    // (implicit barrier) gather the reactions
#pragma omp for schedule(static)
    for (int j = 0; j < n; ++j) {
      if constexpr (Sleep) {
        if (skip && sl[j] && anb[j] == 0) continue;
      }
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
    }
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
    for (int i = 0; i < n; ++i) {
      const double xi = x[i], yi = y[i], ai = rad[i];
      for (int k = start[i], ke = start[i + 1]; k < ke; ++k) {
        const int j = nbr[k];
        double dx = wrapDx(xi - x[j], Lx);
        const double dy = yi - y[j];
        const double cut = ai + rad[j];
        const double r2 = dx * dx + dy * dy;
        if (r2 >= cut * cut) continue;
        const double inv_r = 1.0 / std::sqrt(r2);
        const double nx = dx * inv_r, ny = dy * inv_r;
        double cx = xi - ai * nx;
        if (cx >= 0.5 * Lx) cx -= Lx;
        if (cx < -0.5 * Lx) cx += Lx;
        contacts_.push_back({i, j, pfx[k], pfy[k], dx, dy, cx, yi - ai * ny});
      }
    }
  }
}

// ---------------------------------------------------------------- sleeping
//
// Box2D puts whole islands (connected contact graphs) to sleep.  Here the
// bed is one island (every grain touches its neighbours), so sleeping is per
// grain, with the wake rule taken from the bottom friction itself: in this
// engine a grain at rest whose in-plane force stays at or below mu_b m g
// stays exactly at rest (bottom.h), so freezing it changes nothing in its
// translation.  A grain falls asleep after its speed and a|w| stayed below
// sleep.velocity and its force |F| and torque |tau|/a below mu_b m g for
// sleep.time; then v = w = 0 (that kinetic energy is booked to
// ledger.dissipated_sleep), it is not integrated, and its pairs with other
// sleepers are not evaluated.  It wakes, on the same step, as soon as its
// force (which is always complete: awake pairs are evaluated, frozen pairs
// stored) exceeds mu_b m g or its torque exceeds a mu_b m g.  What sleeping
// leaves out is the slow spin of resting grains under torques below
// a mu_b m g, the sub-threshold velocity zeroed on falling asleep, and the
// dashpot part of a frozen pair's stored force.
void Engine::initSleep() {
  if (!sleep_on_) return;
  const int n = s_.size();
  asleep_.assign(n, 0);
  for (int i = s_.mobileEnd(); i < n; ++i) asleep_[i] = 1;  // walls never move
  calm_time_.assign(n, 0.0);
  pairs_for_rebuild_ = -1;  // recount awake neighbours
}

int Engine::sleepingCount() const {
  int c = 0;
  for (int i = 1; i < s_.mobileEnd() && i < static_cast<int>(asleep_.size()); ++i) c += asleep_[i];
  return c;
}

void Engine::setAsleep(int i, bool on) {
  if ((asleep_[i] != 0) == on) return;
  asleep_[i] = on ? 1 : 0;
  const int d = on ? -1 : 1;
  for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) awake_nbrs_[nl_.nbr[k]] += d;
  for (int r = rstart_[i]; r < rstart_[i + 1]; ++r) {
    const int k = rpair_[r];
    const int owner = static_cast<int>(std::upper_bound(nl_.start.begin(), nl_.start.end(), k) - nl_.start.begin()) - 1;
    awake_nbrs_[owner] += d;
  }
  if (!on) calm_time_[i] = 0.0;
}

double Engine::bottomFrictionLimit(int i) const {
  const double mg = scene_.bottom.mu_b * scene_.bottom.g;
  return scene_.bottom.mass_weighted ? mg * s_.mass[i] : mg;
}

void Engine::wakePass() {
  const State& s = s_;
  const int n1 = s.mobileEnd();
  int wake = 0;
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static) reduction(+ : wake)
  for (int i = 1; i < n1; ++i) {
    if (!asleep_[i]) continue;
    const double fs = bottomFrictionLimit(i), a = s.radius[i];
    if (s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] > fs * fs || s.tq[i] * s.tq[i] > a * a * fs * fs) ++wake;
  }
  if (wake > 0) {
    for (int i = 1; i < n1; ++i) {
      if (!asleep_[i]) continue;
      const double fs = bottomFrictionLimit(i), a = s.radius[i];
      if (s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] > fs * fs || s.tq[i] * s.tq[i] > a * a * fs * fs) setAsleep(i, false);
    }
  }
  for (const External& ex : external_)
    if (ex.i > 0 && ex.i < n1) setAsleep(ex.i, false);
}

void Engine::sleepPass() {
  State& s = s_;
  const int n1 = s.mobileEnd();
  const double vs2 = scene_.sleep.velocity * scene_.sleep.velocity;
  const double T = scene_.sleep.time, dt = dt_;
  int fall = 0;
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static) reduction(+ : fall)
  for (int i = 1; i < n1; ++i) {
    if (asleep_[i]) continue;
    const double fs = bottomFrictionLimit(i), a = s.radius[i];
    const bool calm = s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i] < vs2 && a * a * s.w[i] * s.w[i] < vs2 &&
                      s.fx[i] * s.fx[i] + s.fy[i] * s.fy[i] < fs * fs && s.tq[i] * s.tq[i] < a * a * fs * fs;
    calm_time_[i] = calm ? calm_time_[i] + dt : 0.0;
    if (calm_time_[i] >= T) ++fall;
  }
  if (fall == 0) return;
  double ke = 0;
  for (int i = 1; i < n1; ++i) {
    if (asleep_[i] || calm_time_[i] < T) continue;
    bool pushed = false;
    for (const External& ex : external_) pushed |= ex.i == i;
    if (pushed) continue;
    ke += 0.5 * s.mass[i] * (s.vx[i] * s.vx[i] + s.vy[i] * s.vy[i]) + 0.5 * s.w[i] * s.w[i] / s.inv_inertia[i];
    s.vx[i] = s.vy[i] = s.w[i] = 0.0;
    s.vpx[i] = s.vpy[i] = s.wp[i] = 0.0;
    calm_time_[i] = 0.0;
    setAsleep(i, true);
  }
  if (ledger_on_) ledger_.dissipated_sleep += ke;
}

void Engine::dispatchForces(bool record) {
  const bool f = friction_on_, l = ledger_on_;
  if (buffered_) {
    if (sleep_on_) {
      if (f && l) computeForcesBuffered<true, true, true>(record);
      else if (f) computeForcesBuffered<true, false, true>(record);
      else if (l) computeForcesBuffered<false, true, true>(record);
      else computeForcesBuffered<false, false, true>(record);
    } else {
      if (f && l) computeForcesBuffered<true, true, false>(record);
      else if (f) computeForcesBuffered<true, false, false>(record);
      else if (l) computeForcesBuffered<false, true, false>(record);
      else computeForcesBuffered<false, false, false>(record);
    }
    return;
  }
  if (mixed_) dispatchSerial<true>(record);
  else dispatchSerial<false>(record);
}

template <bool Mixed>
void Engine::dispatchSerial(bool record) {
  const bool f = friction_on_, l = ledger_on_;
  if (record) {
    if (f && l) computeForces<true, true, true, Mixed>();
    else if (f) computeForces<true, false, true, Mixed>();
    else if (l) computeForces<false, true, true, Mixed>();
    else computeForces<false, false, true, Mixed>();
  } else {
    if (f && l) computeForces<true, true, false, Mixed>();
    else if (f) computeForces<true, false, false, Mixed>();
    else if (l) computeForces<false, true, false, Mixed>();
    else computeForces<false, false, false, Mixed>();
  }
}

// ---------------------------------------------------------------- step

// ---------------------------------------------------------------- health

void Engine::fail(const std::string& what, std::vector<int> particles) {
  char when[96];
  std::snprintf(when, sizeof when, " (step %llu, t = %.6g t0)", static_cast<unsigned long long>(s_.step), s_.time);
  failure_ = std::make_shared<HealthError>(what + when, s_.step, s_.time, std::move(particles));
  throw *failure_;
}

void Engine::checkFinite(double) {
  std::vector<int> bad;
  std::string first;
  for (int i = 0; i < s_.mobileEnd(); ++i) {
    if (std::isfinite(s_.vx[i]) && std::isfinite(s_.vy[i]) && std::isfinite(s_.w[i]) && std::isfinite(s_.x[i]) &&
        std::isfinite(s_.y[i]))
      continue;
    if (bad.size() < 16) bad.push_back(i);
  }
  std::string list;
  for (int i : bad) list += (list.empty() ? "" : ", ") + std::to_string(i);
  fail("health: non-finite velocity or position of particle(s) " + list +
           " (0 is the intruder): the integration blew up; lower dt_fraction or the drive",
       bad);
}

void Engine::checkOverlap(double max_ov) {
  // Find the pair (rare path: only when the bound is crossed).
  int bi = -1, bj = -1;
  const State& s = s_;
  for (int i = 0; i < s.size() && bi < 0; ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      const int j = nl_.nbr[k];
      double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
      double cut = s.radius[i] + s.radius[j];
      if (cut - std::sqrt(dx * dx + dy * dy) >= max_ov) {
        bi = i;
        bj = j;
        break;
      }
    }
  }
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "health: overlap %.4g d between particles %d and %d exceeds health.max_overlap = %.4g d "
                "(0 is the intruder; indices above N are walls): contacts are too soft for this drive or dt is too large",
                max_ov, bi, bj, scene_.health.max_overlap);
  fail(buf, {bi, bj});
}

void Engine::checkEnergy() {
  // The residual against the energy put in (work by the drive and the
  // initial energy), not against what was dissipated: energy an unstable
  // integration creates is dissipated too, so a dissipation-relative
  // residual stays below one however bad it gets.  Below yield the work is
  // tiny and an honest residual is about a tenth of it, so the default
  // bound (1.0) catches only energy from nowhere.  An absolute floor of
  // 1e-6 kn d^2 per particle keeps round-off in a bed with nothing put in
  // (drag_force = 0) from reading as a blow-up.
  const EnergyLedger L = energy();
  const double put_in = std::fabs(L.work_in) + L.initial;
  const double res = std::fabs(L.residual());
  const double floor = 1e-6 * s_.mobileEnd();
  if (res > floor && res > scene_.health.max_energy_residual * put_in) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "health: energy residual %.4g kn d^2 is %.3g of the energy put in (work %.4g, initial %.4g; bound "
                  "health.max_energy_residual = %.3g): energy appears from nowhere; lower dt_fraction",
                  L.residual(), put_in > 0 ? res / put_in : INFINITY, L.work_in, L.initial,
                  scene_.health.max_energy_residual);
    fail(buf, {});
  }
}

void Engine::checkHealthNow() {
  if (failure_) throw *failure_;
  if (ledger_on_) checkEnergy();
}

void Engine::step(int n, bool record_last) {
  if (failure_) throw *failure_;
  State& s = s_;
  const int n1 = s.mobileEnd();
  const double dt = dt_;
  const double halfLx = 0.5 * s.Lx;
  for (int k = 0; k < n; ++k) {
    auto t0 = Clock::now();
    // Phase 1: half kick, drift, predict.
    // remember v(t) for the prediction
    const uint8_t* sl = sleep_on_ ? asleep_.data() : nullptr;  // sleepers: v = vp = 0, x fixed
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static)
    for (int i = 0; i < n1; ++i) {
      if (sl && sl[i]) continue;
      s.vpx[i] = s.vx[i];
      s.vpy[i] = s.vy[i];
      s.wp[i] = s.w[i];
    }
    kick();
    {
      // the intruder (it alone counts its images), then the grains
      s.vpx[0] = 2.0 * s.vx[0] - s.vpx[0];
      s.vpy[0] = 2.0 * s.vy[0] - s.vpy[0];
      s.wp[0] = 2.0 * s.w[0] - s.wp[0];
      double xn = s.x[0] + dt * s.vx[0];
      if (xn >= halfLx) {
        xn -= s.Lx;
        ++s.intruder_image;
      } else if (xn < -halfLx) {
        xn += s.Lx;
        --s.intruder_image;
      }
      s.x[0] = xn;
      s.y[0] += dt * s.vy[0];
    }
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static)
    for (int i = 1; i < n1; ++i) {
      if (sl && sl[i]) continue;
      s.vpx[i] = 2.0 * s.vx[i] - s.vpx[i];
      s.vpy[i] = 2.0 * s.vy[i] - s.vpy[i];
      s.wp[i] = 2.0 * s.w[i] - s.wp[i];
      if (mixed_) refreshPacked(i);
      double xn = s.x[i] + dt * s.vx[i];
      if (xn >= halfLx) xn -= s.Lx;
      else if (xn < -halfLx) xn += s.Lx;
      s.x[i] = xn;
      s.y[i] += dt * s.vy[i];
    }
    if (mode_ != DriveMode::Force) applyDriveConstraint();
    if (ledger_on_) {
      // Work by the drive over this step.  Force mode: F_drag times the
      // drift, exact for Verlet.  Velocity mode: minus the contact force's
      // work on the held intruder (the controller's power).
      if (mode_ == DriveMode::Force) ledger_.work_in += drag_force_ * dt * s.vx[0];
      else if (mode_ == DriveMode::Velocity) ledger_.work_in -= intruder_cfx_ * dt * s.vx[0] * 0.5;
      for (const External& ex : external_) ledger_.work_in += dt * (ex.fx * s.vx[ex.i] + ex.fy * s.vy[ex.i]);
    }
    auto t1 = Clock::now();
    profile_.kick_drift += std::chrono::duration<double>(t1 - t0).count();

    // Phase 2: neighbour list.
    if (nl_.update(s)) ++profile_.rebuilds;
    auto t2 = Clock::now();
    profile_.neighbors += std::chrono::duration<double>(t2 - t1).count();

    // Phase 3: forces.
    dispatchForces(record_last && k == n - 1);
    if (sleep_on_) wakePass();
    auto t3 = Clock::now();
    profile_.forces += std::chrono::duration<double>(t3 - t2).count();

    // Phase 4: second half kick.
    if (ledger_on_ && mode_ == DriveMode::Velocity) ledger_.work_in -= intruder_cfx_ * dt * s.vx[0] * 0.5;
    kick();
    if (sleep_on_) sleepPass();
    profile_.kick += since(t3);
    s.time += dt;
    s.intruder_angle += dt * s.w[0];
    ++s.step;
    ++profile_.steps;
    if (ledger_on_ && s.step % static_cast<uint64_t>(scene_.health.check_interval) == 0) checkEnergy();
  }
}

// ---------------------------------------------------------------- observables

IntruderState Engine::intruder() const {
  return {s_.intruderXUnwrapped(), s_.y[0], s_.vx[0], s_.vy[0], s_.w[0],
          intruder_cfx_, intruder_cfy_, intruder_ctq_, s_.intruder_angle};
}

double Engine::kineticEnergy() const {
  double e = 0;
  for (int i = 0; i < s_.mobileEnd(); ++i) {
    e += 0.5 * s_.mass[i] * (s_.vx[i] * s_.vx[i] + s_.vy[i] * s_.vy[i]);
    if (s_.inv_inertia[i] > 0) e += 0.5 * s_.w[i] * s_.w[i] / s_.inv_inertia[i];
  }
  return e;
}

double Engine::elasticEnergy() const {
  double e = 0;
  const State& s = s_;
  for (int i = 0; i < s.size(); ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      int j = nl_.nbr[k];
      double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
      double cut = s.radius[i] + s.radius[j];
      double r2 = dx * dx + dy * dy;
      if (r2 >= cut * cut) continue;
      double delta = cut - std::sqrt(r2);
      e += 0.5 * cp_.kn * delta * delta;
      if (friction_on_) e += 0.5 * cp_.kt * nl_.history[k] * nl_.history[k];
    }
  }
  return e;
}

EnergyLedger Engine::energy() const {
  EnergyLedger l = ledger_;
  l.kinetic = kineticEnergy();
  l.elastic = elasticEnergy();
  return l;
}

double Engine::currentMaxOverlap() const {
  double m = 0;
  const State& s = s_;
  for (int i = 0; i < s.size(); ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      int j = nl_.nbr[k];
      double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
      double cut = s.radius[i] + s.radius[j];
      double r2 = dx * dx + dy * dy;
      if (r2 < cut * cut) m = std::max(m, cut - std::sqrt(r2));
    }
  }
  return m;
}

double Engine::achievedPhi() const {
  double a = 0;
  for (int i = 0; i < s_.mobileEnd(); ++i) a += M_PI * s_.radius[i] * s_.radius[i];
  return a / scene_.derived.free_area;
}

uint64_t Engine::stateHash() const {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, size_t bytes) {
    const unsigned char* c = static_cast<const unsigned char*>(p);
    for (size_t b = 0; b < bytes; ++b) {
      h ^= c[b];
      h *= 1099511628211ull;
    }
  };
  for (const auto* v : {&s_.x, &s_.y, &s_.vx, &s_.vy, &s_.w})
    mix(v->data(), v->size() * sizeof(double));
  // the tangential history of the pairs in contact, with their indices: the
  // list's other (zero) entries depend on when it was last rebuilt, which
  // does not change the dynamics (a restarted run rebuilds at another step)
  for (int i = 0; i < s_.size(); ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      if (nl_.history[k] == 0.0) continue;
      const int32_t ij[2] = {i, nl_.nbr[k]};
      mix(ij, sizeof ij);
      mix(&nl_.history[k], sizeof(double));
    }
  }
  mix(&s_.time, sizeof(s_.time));
  mix(&s_.intruder_image, sizeof(s_.intruder_image));
  return h;
}

}  // namespace granular_drag
