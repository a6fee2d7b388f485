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

#include "granular_drag/core/bottom.h"
#include "granular_drag/core/engine.h"

namespace granular_drag {

// Phase 1: remember v(t) for the prediction, half kick, then drift and
// predict: the intruder first (it alone counts its periodic images), then
// the grains.  Sleepers have v = vp = 0 and stay where they are: with
// sleeping on, the loops visit the awake grains only (sleep.cpp, "The
// active set").
void Engine::kickDrift() {
  State& s = s_;
  const int n1 = s.mobileEnd();
  const double dt = dt_;
  const double halfLx = 0.5 * s.Lx;
  const int32_t* aw = sleep_on_ ? awakeGrains().data() : nullptr;
  const int m = sleep_on_ ? static_cast<int>(awake_.size()) : n1 - 1;
  auto remember = [&](int i) {
    s.vpx[i] = s.vx[i];
    s.vpy[i] = s.vy[i];
    s.wp[i] = s.w[i];
  };
  remember(0);
  if (aw) {
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static)
    for (int r = 0; r < m; ++r) remember(aw[r]);
  } else {
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static)
    for (int i = 1; i < n1; ++i) remember(i);
  }
  kick();
  {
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
  auto drift = [&](int i) {
    s.vpx[i] = 2.0 * s.vx[i] - s.vpx[i];
    s.vpy[i] = 2.0 * s.vy[i] - s.vpy[i];
    s.wp[i] = 2.0 * s.w[i] - s.wp[i];
    double xn = s.x[i] + dt * s.vx[i];
    if (xn >= halfLx)
      xn -= s.Lx;
    else if (xn < -halfLx)
      xn += s.Lx;
    s.x[i] = xn;
    s.y[i] += dt * s.vy[i];
  };
  if (aw) {
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static)
    for (int r = 0; r < m; ++r) drift(aw[r]);
  } else {
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static)
    for (int i = 1; i < n1; ++i) drift(i);
  }
  if (mode_ != DriveMode::Force) applyDriveConstraint();
  if (ledger_on_) {
    // Work by the drive over this step.  Force mode: F_drag times the
    // drift, exact for Verlet.  Velocity mode: minus the contact force's
    // work on the held intruder (the controller's power), half here and
    // half in secondKick.
    if (mode_ == DriveMode::Force)
      ledger_.work_in += drag_force_ * dt * s.vx[0];
    else if (mode_ == DriveMode::Velocity)
      ledger_.work_in -= intruder_cfx_ * dt * s.vx[0] * 0.5;
    for (const External& ex : external_) ledger_.work_in += dt * (ex.fx * s.vx[ex.i] + ex.fy * s.vy[ex.i]);
  }
}

// Phase 4 (after the forces): the second half of the controller's work,
// then the second half kick.
void Engine::secondKick() {
  if (ledger_on_ && mode_ == DriveMode::Velocity) ledger_.work_in -= intruder_cfx_ * dt_ * s_.vx[0] * 0.5;
  kick();
}

// Half kick of the mobile grains with bottom friction; the intruder per mode.
// The grains are taken in fixed blocks of kBlock particles; the bottom
// dissipation is summed per block and the blocks in order, so the ledger is
// the same for every thread count.  Sleeping grains are skipped: with
// sleeping on, each block visits its awake grains only (awake_blk_).
void Engine::kick() {
  State& s = s_;
  const double h = 0.5 * dt_;
  if (mode_ == DriveMode::Force) {
    s.vx[0] += h * s.fx[0] * s.inv_mass[0];
    s.vy[0] += h * s.fy[0] * s.inv_mass[0];
    s.w[0] += h * s.tq[0] * s.inv_inertia[0];
  } else {
    applyDriveConstraint();
  }
  switch (scene_.bottom.law) {
    case BottomLaw::Static:
      kickGrains<BottomLaw::Static>(h);
      break;
    case BottomLaw::Regularised:
      kickGrains<BottomLaw::Regularised>(h);
      break;
    case BottomLaw::Kinetic:
      kickGrains<BottomLaw::Kinetic>(h);
      break;
  }
}

template <BottomLaw Law>
void Engine::kickGrains(double h) {
  State& s = s_;
  const double J = scene_.bottom.mu_b * scene_.bottom.g * h;
  const double v_reg = scene_.bottom.v_reg;
  const bool mass_weighted = scene_.bottom.mass_weighted;
  const int n1 = s.mobileEnd();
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
  const int32_t* aw = sleep_on_ ? awakeGrains().data() : nullptr;
  const int32_t* awb = sleep_on_ ? awake_blk_.data() : nullptr;
#pragma omp parallel for num_threads(nt_) if (nt_ > 1) schedule(static) reduction(+ : checksum)
  for (int b = 0; b < nb; ++b) {
    double diss = 0;
    auto one = [&](int i) {
      const double v0x = vxa[i], v0y = vya[i];
      double vx = v0x + h * fxa[i] * im[i];
      double vy = v0y + h * fya[i] * im[i];
      // mass-weighted friction removes the same speed from every grain;
      // the per-grain force (bottom.mass_weighted = false) removes J m_s/m_i
      diss += bottomKick<Law>(vx, vy, mass_weighted ? J : J * im[i], v_reg, ma[i], v0x, v0y);
      vxa[i] = vx;
      vya[i] = vy;
      wa[i] += h * tqa[i] * ii[i];
      checksum += vx + vy + wa[i];
    };
    if (aw) {
      for (int r = awb[b], re = awb[b + 1]; r < re; ++r) one(aw[r]);
    } else {
      const int i0 = 1 + b * kBlock, i1 = std::min(n1, i0 + kBlock);
      for (int i = i0; i < i1; ++i) one(i);
    }
    blk[b] = diss;
  }
  if (ledger_on_) {
    double diss = 0;
    for (int b = 0; b < nb; ++b) diss += blk[b];
    ledger_.dissipated_bottom += diss;
  }
  if (!std::isfinite(checksum)) checkFinite();  // health.cpp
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
