// The contact law for one pair: linear spring-dashpot normal force with no
// attraction, and a Cundall-Strack tangential spring-dashpot capped by
// Coulomb friction.  The paper's Sec. 2 ("linear spring kn + dashpot eta_n",
// "kt, eta_t", "sliding friction mu", its ref. [10]); LAMMPS gran/hooke/history
// is the same law with a mass-scaled dashpot.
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
#pragma once

#include <cmath>

namespace granular_drag {

// R is the arithmetic of the velocity-dependent part of the law: double, or
// float under compute.mixed_precision (engine.cpp, "Mixed precision"); the
// overlap itself always arrives in double.
template <typename R>
struct ContactParamsT {
  R kn, kt, eta_n, eta_t, mu;
};
using ContactParams = ContactParamsT<double>;

template <typename R>
struct PairForceT {
  R fn;       // normal force on i (>= 0)
  R ft;       // tangential force on i along t
  R xi;       // updated tangential stretch
  R p_n;      // dissipation rate of the normal part (kn delta - F_n) v_n
  R p_tdash;  // tangential dashpot dissipation rate eta_t v_t^2 (while sticking)
  bool sliding;
};
using PairForce = PairForceT<double>;

// Evaluates the law for one pair in contact (delta > 0).  `xi_old` is the
// stretch from the previous step; `dt` advances it.  Friction terms are
// skipped entirely at compile time when Friction is false.
template <bool Friction, typename R = double>
inline PairForceT<R> contactForce(const ContactParamsT<R>& c, R delta, R v_n, R v_t, R xi_old, R dt) {
  PairForceT<R> r;
  R fn = c.kn * delta - c.eta_n * v_n;
  if (fn < R(0)) fn = R(0);  // no attraction
  r.fn = fn;
  r.p_n = (c.kn * delta - fn) * v_n;
  if constexpr (Friction) {
    R xi = xi_old + v_t * dt;
    R ft = -c.kt * xi - c.eta_t * v_t;
    const R cap = c.mu * fn;
    r.sliding = std::fabs(ft) > cap;
    if (r.sliding) {
      ft = std::copysign(cap, ft);
      xi = -(ft + c.eta_t * v_t) / c.kt;
      r.p_tdash = R(0);
    } else {
      r.p_tdash = c.eta_t * v_t * v_t;
    }
    r.ft = ft;
    r.xi = xi;
  } else {
    r.ft = R(0);
    r.xi = R(0);
    r.p_tdash = R(0);
    r.sliding = false;
  }
  return r;
}

}  // namespace granular_drag
