// The whole contact law for one pair, geometry, force and ledger share
// together (the way LIGGGHTS' GranularModel keeps a pair's geometry and law
// in one place): linear spring-dashpot normal force with no attraction, and
// a Cundall-Strack tangential spring-dashpot capped by Coulomb friction.
// The paper's Sec. 2 ("linear spring kn + dashpot eta_n", "kt, eta_t",
// "sliding friction mu", its ref. [10]); docs/physics.md, "Contact law".
// LAMMPS gran/hooke/history is the same law with a mass-scaled dashpot.
//
// Conventions (2D):
//   n  = (r_i - r_j)/|r_i - r_j|  points from j to i;  t = (-n_y, n_x)
//   delta = a_i + a_j - |r_i - r_j| > 0 in contact
//   v_n = (v_i - v_j).n  (< 0 approaching)
//   v_t = (v_i - v_j).t - (a_i w_i + a_j w_j)   (slip velocity of i's contact
//         point relative to j's, along t)
//   F_n = max(0, kn delta - eta_n v_n)          force on i along n
//   xi  += v_t dt;  F_t = -kt xi - eta_t v_t;   if |F_t| > mu F_n:
//         F_t = mu F_n sign(F_t), xi = -(F_t + eta_t v_t)/kt  (spring re-set on
//         the cone; LAMMPS gran/hooke/history does the same)
//   force on i  = F_n n + F_t t;  on j the opposite
//   torque on i = -a_i F_t;  torque on j = -a_j F_t
//
// Everything here is inline and templated on Friction only: every force
// kernel (forces.cpp's serial and buffered ones, forces_slabs.cpp's, and
// forces_vector.cpp's vectorised law pass) calls evaluatePair and takes the
// ledger's shares from tangentialLoss and releasedSpringEnergy, so every
// pair is evaluated with the same operations in the same order whatever
// the kernel or the thread count (bitwise the same forces and ledger).
#pragma once

#include <cmath>

namespace granular_drag {

struct ContactParams {
  double kn, kt, eta_n, eta_t, mu;
};

struct PairForce {
  double fn;       // normal force on i (>= 0)
  double ft;       // tangential force on i along t
  double xi;       // updated tangential stretch
  double p_n;      // dissipation rate of the normal part (kn delta - F_n) v_n
  double p_tdash;  // tangential dashpot dissipation rate eta_t v_t^2 (while sticking)
  bool sliding;
};

// The law proper, for one pair in contact (delta > 0).  `xi_old` is the
// stretch from the previous step; `dt` advances it.  Friction terms are
// skipped entirely at compile time when Friction is false.
template <bool Friction>
inline PairForce contactForce(const ContactParams& c, double delta, double v_n, double v_t, double xi_old,
                              double dt) {
  PairForce r;
  double fn = c.kn * delta - c.eta_n * v_n;
  if (fn < 0.0) fn = 0.0;  // no attraction
  r.fn = fn;
  r.p_n = (c.kn * delta - fn) * v_n;
  if constexpr (Friction) {
    double xi = xi_old + v_t * dt;
    double ft = -c.kt * xi - c.eta_t * v_t;
    const double cap = c.mu * fn;
    r.sliding = std::fabs(ft) > cap;
    if (r.sliding) {
      ft = std::copysign(cap, ft);
      xi = -(ft + c.eta_t * v_t) / c.kt;
      r.p_tdash = 0.0;
    } else {
      r.p_tdash = c.eta_t * v_t * v_t;
    }
    r.ft = ft;
    r.xi = xi;
  } else {
    r.ft = 0.0;
    r.xi = 0.0;
    r.p_tdash = 0.0;
    r.sliding = false;
  }
  return r;
}

// One pair in contact (r2 < cut^2), from the list iterator's geometry
// (pairs.h: dx, dy = r_i - r_j minimum image, r2 = |.|^2, cut = a_i + a_j)
// and the relative predicted velocity dv = v_i - v_j: unit normal, overlap,
// slip velocity, the law, and the force on i in x, y.
struct PairEval {
  double nx, ny, delta, v_t, xi_old, Fx, Fy;
  PairForce pf;
};

template <bool Friction>
inline PairEval evaluatePair(const ContactParams& c, double dt, double dx, double dy, double r2, double cut,
                             double dvx, double dvy, double ai, double aj, double wi, double wj,
                             double xi_old) {
  PairEval e;
  const double r = std::sqrt(r2);
  const double inv_r = 1.0 / r;
  e.nx = dx * inv_r;
  e.ny = dy * inv_r;
  e.delta = cut - r;
  const double v_n = dvx * e.nx + dvy * e.ny;
  // t = (-ny, nx); slip of i's contact point relative to j's
  e.v_t = -dvx * e.ny + dvy * e.nx - (ai * wi + aj * wj);
  e.xi_old = xi_old;
  e.pf = contactForce<Friction>(c, e.delta, v_n, e.v_t, xi_old, dt);
  e.Fx = e.pf.fn * e.nx - e.pf.ft * e.ny;
  e.Fy = e.pf.fn * e.ny + e.pf.ft * e.nx;
  return e;
}

// The tangential energy one pair in contact lost this step: the work taken
// from the motion, -F_t v_t dt, minus what the spring stored,
// 1/2 kt (xi^2 - xi_old^2) (docs/physics.md, "Energy ledger"); xi_old is
// e.xi_old, passed apart so that the vectorised pass gives its register
// copy.  always_inline, as the next one: left to GCC, the vectorised pass
// with the ledger ran 2.4 % slower (the same bits; granular_drag_bench
// --ledger, 5 alternating rounds).
__attribute__((always_inline)) inline double tangentialLoss(const ContactParams& c, double dt,
                                                            const PairEval& e, double xi_old) {
  return -e.pf.ft * e.v_t * dt - 0.5 * c.kt * (e.pf.xi * e.pf.xi - xi_old * xi_old);
}

// The energy a released tangential spring held, 1/2 kt xi^2.
__attribute__((always_inline)) inline double releasedSpringEnergy(const ContactParams& c, double xi) {
  return 0.5 * c.kt * xi * xi;
}

// The ledger's share of one pair in contact: the normal dashpot, and the
// tangential loss, booked as sliding or as tangential dashpot.
template <bool Friction>
inline void ledgerPair(const ContactParams& c, double dt, const PairEval& e, double& d_n, double& d_t,
                       double& d_s) {
  d_n += e.pf.p_n * dt;
  if constexpr (Friction) {
    const double lost = tangentialLoss(c, dt, e, e.xi_old);
    if (e.pf.sliding)
      d_s += lost;
    else
      d_t += lost;
  }
}

// A listed pair out of contact: its tangential spring is released, and the
// energy it held (1/2 kt xi^2) is booked as sliding loss.
template <bool Friction, bool Ledger>
inline void separatePair(const ContactParams& c, double& xi, double& d_s) {
  if constexpr (Friction) {
    if constexpr (Ledger) d_s += releasedSpringEnergy(c, xi);
    xi = 0.0;
  }
}

// Elastic energy stored in one pair in contact: 1/2 kn delta^2 in the normal
// spring and (friction on) 1/2 kt xi^2 in the tangential one; added to `e`
// in that order.
inline void addPairElasticEnergy(const ContactParams& c, bool friction, double delta, double xi, double& e) {
  e += 0.5 * c.kn * delta * delta;
  if (friction) e += 0.5 * c.kt * xi * xi;
}

}  // namespace granular_drag
