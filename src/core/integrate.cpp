// Integration: the two halves of velocity Verlet (kick-drift-kick) and the
// drive constraint (docs/physics.md, "Time integration").
//
// 1. Velocity-dependent forces (the dashpots) need v at the force time
//    t + dt, which Verlet does not have yet.  LAMMPS uses v(t + dt/2), an
//    O(dt) lag.  Here the dashpots use the prediction
//        v_pred(t + dt) = 2 v(t + dt/2) - v(t)  ( = v(t) + dt a(t) )
//    which is O(dt^2) accurate and costs one fused multiply-add per particle.
// 2. Bottom friction acts inside each half kick as an impulse cap
//    (bottom.h): no chatter, exact stop, exact static friction; or, by
//    bottom.law, regularised or kinetic-only (bottom.h).
//
// Energy ledger (when enabled): the work by the drive is accumulated per
// step from the same quantities the integrator uses, so the balance residual
// measures the integration error alone.
#include <algorithm>
#include <cmath>
#include <type_traits>

#include "granular_drag/core/bottom.h"
#include "granular_drag/core/engine.h"
#include "simd_clones.h"
#include "team.h"

namespace granular_drag {

// Phase 1: remember v(t) for the prediction, half kick, then drift and
// predict: the intruder first (it alone counts its periodic images), then
// the grains.  Sleepers have v = vp = 0 and stay where they are.
//
// The grains' half kick, drift and prediction are one pass (kickGrains with
// Drift): v(t) is held in registers instead of being copied to vp and read
// back, and the arrays are streamed once instead of three times.  The
// operations, and so the bits, are those of the three separate loops.
void Engine::kickDrift() {
  kickDriftIntruder();
  kickAllGrains(true);
  driveWork();
}

// kickDrift's intruder part: v(t) kept, the half kick, the drift (counting
// its periodic images), the prediction, the drive constraint.  (Before the
// grains' or after: the grains' kick reads nothing of the intruder.)
void Engine::kickDriftIntruder() {
  State& s = s_;
  const double dt = dt_;
  const double halfLx = 0.5 * s.Lx;
  s.vpx[0] = s.vx[0];
  s.vpy[0] = s.vy[0];
  s.wp[0] = s.w[0];
  kickIntruder();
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
  if (mode_ != DriveMode::Force) applyDriveConstraint();
}

// kickDrift's ledger part (after the grains' kick: an external force's work
// takes its grain's new velocity).
void Engine::driveWork() {
  if (!ledger_on_) return;
  // Work by the drive over this step.  Force mode: F_drag times the
  // drift, exact for Verlet.  Velocity mode: minus the contact force's
  // work on the held intruder (the controller's power), half here and
  // half in secondKick.
  State& s = s_;
  const double dt = dt_;
  if (mode_ == DriveMode::Force)
    ledger_.work_in += drag_force_ * dt * s.vx[0];
  else if (mode_ == DriveMode::Velocity)
    ledger_.work_in -= intruder_cfx_ * dt * s.vx[0] * 0.5;
  for (const External& ex : external_) ledger_.work_in += dt * (ex.fx * s.vx[ex.i] + ex.fy * s.vy[ex.i]);
}

// Phase 4 (after the forces): the second half of the controller's work,
// then the second half kick.
void Engine::secondKick() {
  secondKickIntruder();
  kickAllGrains(false);
}

void Engine::secondKickIntruder() {
  if (ledger_on_ && mode_ == DriveMode::Velocity) ledger_.work_in -= intruder_cfx_ * dt_ * s_.vx[0] * 0.5;
  kickIntruder();
}

// Half kick of the mobile grains with bottom friction (drift: and their
// drift).  The grains are taken in fixed blocks of kBlock particles; the
// bottom dissipation is summed per block and the blocks in order, so the
// ledger is the same for every thread count.  Sleeping grains are skipped.
void Engine::kickAllGrains(bool drift) {
  const int nb = kickBlocks();
  int bad = 0;
  // One thread: a plain loop, not a region with if (false), which libgomp
  // still runs as a team of one and leaves with a futex wake: a system call
  // a region, two a step (25,000 in the default 1000 t0 run), and 2.6 % of
  // that run's user CPU at N = 2000 (docs/PERFORMANCE.md, "One thread
  // without OpenMP, and the ledger's kicks vectorised").
  if (nt_run_ > 1) {
#pragma omp parallel num_threads(nt_run_) reduction(| : bad)
    {
      int b0, b1;
      team::share(nb, team::teamSize(), team::threadId(), b0, b1);
      bad |= kickGrainRange(drift, b0, b1);
    }
  } else {
    bad = kickGrainRange(drift, 0, nb);
  }
  kickGrainsEnd(nb, bad);
}

// The intruder's half kick: by its force (force mode), else the imposed
// velocity.
void Engine::kickIntruder() {
  State& s = s_;
  const double h = 0.5 * dt_;
  if (mode_ == DriveMode::Force) {
    s.vx[0] += h * s.fx[0] * s.inv_mass[0];
    s.vy[0] += h * s.fy[0] * s.inv_mass[0];
    s.w[0] += h * s.tq[0] * s.inv_inertia[0];
  } else {
    applyDriveConstraint();
  }
}

// The grains' half kick (and with Drift their drift).  The body is one
// function of a block of grains (kickBlock); without sleepers and
// with the static law it has no branch (bottomFrictionKickSelect), and
// without the ledger no ordered sum, so the compiler vectorises it (the
// arrays are __restrict locals of that function: through a lambda's
// captures or OpenMP's shared struct the compiler cannot tell that they do
// not overlap).  The finiteness check is an OR of "c - c != 0" over
// c = vx + vy + w (true for NaN and inf only), which any order gives alike.
// The per-block dissipation sums stay in grain order (the ledger's bits do
// not depend on the thread count).
namespace {

struct KickArrays {
  double *vx, *vy, *w, *vpx, *vpy, *wp, *x, *y;
  const double *fx, *fy, *tq, *inv_mass, *inv_inertia, *mass;
  const int32_t* awake;      // sleeping on: the awake grains, ascending (else null)
  const int32_t* awake_blk;  // their offsets per block of kBlock grains
};

constexpr int kKickBlock = 256;  // Engine::kBlock (private there; kickGrainsAs checks)

struct KickParams {
  double h, J, v_reg, dt, Lx;
  bool mass_weighted;
};

// Grains [i0, i1), or (Sleep) the awake grains awake[r], r in [i0, i1):
// returns the plate dissipation
// (Ledger), ORs into bad.  No lambda here: through a closure's captures the
// __restrict of the arrays is lost.
template <BottomLaw Law, bool Drift, bool Ledger, bool Sleep>
__attribute__((always_inline)) inline double kickBlockOf(
    double* __restrict vxa, double* __restrict vya, double* __restrict wa, double* __restrict vpx,
    double* __restrict vpy, double* __restrict wp, double* __restrict xa, double* __restrict ya,
    const double* __restrict fxa, const double* __restrict fya, const double* __restrict tqa,
    const double* __restrict im, const double* __restrict ii, const double* __restrict ma,
    const int32_t* __restrict awake, const KickParams& P, int i0, int i1, int& bad) {
  const double h = P.h, J = P.J, v_reg = P.v_reg, dt = P.dt, Lx = P.Lx, halfLx = 0.5 * P.Lx;
  // J or J m_s/m_i without a select: mw is 1 or 0, so mw + (1 - mw) im is
  // exactly 1 or im (a select on a loop-invariant flag is not vectorised)
  const double mw = P.mass_weighted ? 1.0 : 0.0;
  // the plate dissipation of each grain, summed in grain order after the
  // loop (an ordered sum inside it would keep the loop from vectorising)
  double dblk[Ledger ? kKickBlock : 1];
  long long bad_b = 0;  // 64-bit lanes, like the comparison of doubles
  for (int r = i0; r < i1; ++r) {
    int i = r;
    if constexpr (Sleep) i = awake[r];
    const double v0x = vxa[i], v0y = vya[i], w0 = wa[i];
    double vx = v0x + h * fxa[i] * im[i];
    double vy = v0y + h * fya[i] * im[i];
    // mass-weighted friction removes the same speed from every grain;
    // the per-grain force (bottom.mass_weighted = false) removes J m_s/m_i
    const double Ji = J * (mw + (1.0 - mw) * im[i]);
    double d;
    if constexpr (Law == BottomLaw::Static)
      d = bottomFrictionKickSelect<Ledger>(vx, vy, Ji, ma[i], v0x, v0y);
    else
      d = bottomKick<Law>(vx, vy, Ji, v_reg, ma[i], v0x, v0y);
    if constexpr (Ledger) dblk[r - i0] = d;
    const double w1 = w0 + h * tqa[i] * ii[i];
    vxa[i] = vx;
    vya[i] = vy;
    wa[i] = w1;
    const double c = vx + vy + w1;
    bad_b |= static_cast<long long>((c - c) != 0.0);
    if constexpr (Drift) {
      // v_pred(t + dt) = 2 v(t + dt/2) - v(t), then the drift (wrapped in x)
      vpx[i] = 2.0 * vx - v0x;
      vpy[i] = 2.0 * vy - v0y;
      wp[i] = 2.0 * w1 - w0;
      const double xn = xa[i] + dt * vx;
      xa[i] = xn >= halfLx ? xn - Lx : xn < -halfLx ? xn + Lx : xn;
      ya[i] += dt * vy;
    }
  }
  bad |= bad_b != 0;
  double diss = 0;
  if constexpr (Ledger)
    for (int r = i0; r < i1; ++r) diss += dblk[r - i0];
  return diss;
}

// The arrays as __restrict parameters (restrict-qualified locals copied from
// a struct do not tell the compiler that they are disjoint).
template <BottomLaw Law, bool Drift, bool Ledger, bool Sleep>
double kickBlock(const KickArrays& A, const KickParams& P, int i0, int i1, int& bad) {
  return kickBlockOf<Law, Drift, Ledger, Sleep>(A.vx, A.vy, A.w, A.vpx, A.vpy, A.wp, A.x, A.y, A.fx, A.fy,
                                                A.tq, A.inv_mass, A.inv_inertia, A.mass, A.awake, P, i0, i1,
                                                bad);
}

// The common cases (static law, nobody asleep), with and without the drift
// and the ledger, compiled for AVX-512, AVX2 and baseline x86-64
// (simd_clones.h), chosen at load time by the CPU.  Baseline SSE2 cannot
// vectorise the loop (no 64-bit lane select for the finiteness OR); AVX2
// can.  No FMA is enabled in any, so every clone does the same multiplies
// and adds: the same bits.  With the ledger (the paper scenes keep it on)
// each grain's dissipation goes to a block buffer and is summed in grain
// order after the loop: the same additions in the same order as a sum
// inside it.  target_clones does not apply to templates, hence one named
// function a variant (drift, ledger), defined by one macro together with
// the kickBlock specialisation that calls it.
#define GD_KICK_STATIC(D, L)                                                                                 \
  GD_SIMD_CLONES double kickBlockStatic_##D##_##L(const KickArrays& A, const KickParams& P, int i0, int i1,  \
                                                  int& bad) {                                                \
    return kickBlockOf<BottomLaw::Static, D, L, false>(A.vx, A.vy, A.w, A.vpx, A.vpy, A.wp, A.x, A.y, A.fx,  \
                                                       A.fy, A.tq, A.inv_mass, A.inv_inertia, A.mass,        \
                                                       nullptr, P, i0, i1, bad);                             \
  }                                                                                                          \
  template <>                                                                                                \
  double kickBlock<BottomLaw::Static, D, L, false>(const KickArrays& A, const KickParams& P, int i0, int i1, \
                                                   int& bad) {                                               \
    return kickBlockStatic_##D##_##L(A, P, i0, i1, bad);                                                     \
  }
GD_KICK_STATIC(false, false)
GD_KICK_STATIC(true, false)
GD_KICK_STATIC(false, true)
GD_KICK_STATIC(true, true)
#undef GD_KICK_STATIC

}  // namespace

// The grain blocks [b0, b1) of one half kick (blocks of kBlock grains,
// 1 + b kBlock on): each block's plate dissipation into blk_[b] (summed in
// block order by kickGrainsEnd); returns the finiteness flags' OR.  Any
// split of the blocks over threads gives the same bits.  The caller has
// sized blk_ and refreshed the awake list (kickBlocks).
template <BottomLaw Law, bool Drift, bool Ledger>
int Engine::kickGrainsAs(double h, int b0, int b1) {
  static_assert(kBlock == kKickBlock, "kickBlockOf's dissipation buffer holds one block");
  State& s = s_;
  const int n1 = s.mobileEnd();
  double* blk = blk_.data();
  KickArrays A{s.vx.data(),          s.vy.data(),   s.w.data(),  s.vpx.data(),
               s.vpy.data(),         s.wp.data(),   s.x.data(),  s.y.data(),
               s.fx.data(),          s.fy.data(),   s.tq.data(), s.inv_mass.data(),
               s.inv_inertia.data(), s.mass.data(), nullptr,     nullptr};
  if (sleep_on_) {
    A.awake = awake_.data();
    A.awake_blk = awake_blk_.data();
  }
  const KickParams P{h,
                     scene_.bottom.mu_b * scene_.bottom.g * h,
                     scene_.bottom.v_reg,
                     dt_,
                     s.Lx,
                     scene_.bottom.mass_weighted};
  int bad = 0;
  for (int b = b0; b < b1; ++b) {
    const int i0 = 1 + b * kBlock, i1 = std::min(n1, i0 + kBlock);
    blk[b] = A.awake ? kickBlock<Law, Drift, Ledger, true>(A, P, A.awake_blk[b], A.awake_blk[b + 1], bad)
                     : kickBlock<Law, Drift, Ledger, false>(A, P, i0, i1, bad);
  }
  return bad;
}

template <BottomLaw Law, bool Drift>
int Engine::kickGrains(double h, int b0, int b1) {
  return ledger_on_ ? kickGrainsAs<Law, Drift, true>(h, b0, b1) : kickGrainsAs<Law, Drift, false>(h, b0, b1);
}

int Engine::kickGrainRange(bool drift, int b0, int b1) {
  const double h = 0.5 * dt_;
  auto grains = [&](auto law) {
    constexpr BottomLaw L = decltype(law)::value;
    return drift ? kickGrains<L, true>(h, b0, b1) : kickGrains<L, false>(h, b0, b1);
  };
  switch (scene_.bottom.law) {
    case BottomLaw::Static:
      return grains(std::integral_constant<BottomLaw, BottomLaw::Static>{});
    case BottomLaw::Regularised:
      return grains(std::integral_constant<BottomLaw, BottomLaw::Regularised>{});
    case BottomLaw::Kinetic:
      return grains(std::integral_constant<BottomLaw, BottomLaw::Kinetic>{});
  }
  return 0;
}

// Before the grains' blocks of a half kick (one thread): blk_ sized, the
// awake list refreshed (so that the blocks, on any thread, only read it).
int Engine::kickBlocks() {
  const int nb = (s_.mobileEnd() - 1 + kBlock - 1) / kBlock;
  if (static_cast<int>(blk_.size()) < nb) blk_.resize(nb);
  if (sleep_on_) awakeGrains();
  return nb;
}

// After them (one thread): the plate dissipation summed in block order, and
// the finiteness check of the grains (bad) and the intruder.
void Engine::kickGrainsEnd(int nb, int bad) {
  if (ledger_on_) {
    const double* blk = blk_.data();
    double diss = 0;
    for (int b = 0; b < nb; ++b) diss += blk[b];
    ledger_.dissipated_bottom += diss;
  }
  const double c0 = s_.vx[0] + s_.vy[0] + s_.w[0];
  if (bad || !std::isfinite(c0)) checkFinite();  // health.cpp
}

// Velocity and held modes impose the intruder's velocity (and no spin).
void Engine::applyDriveConstraint() {
  if (mode_ == DriveMode::Force) return;
  const double v = mode_ == DriveMode::Velocity ? drive_velocity_ : 0.0;
  s_.vx[0] = s_.vpx[0] = v;
  s_.vy[0] = s_.vpy[0] = 0.0;
  s_.w[0] = s_.wp[0] = 0.0;
}

// The static bottom friction a grain can resist: mu_b m_i g (mass-weighted)
// or mu_b g (bottom.mass_weighted = false).
double Engine::bottomFrictionLimit(int i) const {
  const double mg = scene_.bottom.mu_b * scene_.bottom.g;
  return scene_.bottom.mass_weighted ? mg * s_.mass[i] : mg;
}

}  // namespace granular_drag
