// Bottom-plate friction (Eq. 1's last term, with the m_i the printed equation
// omits): kinetic Coulomb force mu_b m_i g opposite the velocity, static
// while the rest of the in-plane force is below mu_b m_i g.
//
// It is applied as an impulse cap inside each half kick of the integrator:
// after the other forces have changed the velocity to v*, the plate removes
// at most J = mu_b g dt/2 of speed along -v*/|v*|, and stops the grain if
// |v*| <= J.  Hence
//   - a grain at rest with |F| < mu_b m g stays exactly at rest (static);
//   - a sliding grain decelerates at exactly mu_b g and stops within the
//     step where its speed would cross zero, never reversing (no chatter);
//   - above the threshold it accelerates at (F - mu_b m g)/m.
// The dissipation is returned for the ledger: the plate's velocity change
// dv_b = v' - v* against the mean velocity of the half kick, -m dv_b.(v0 + v')/2,
// where v0 is the velocity before the half kick.  The kick's kinetic-energy
// change is then split exactly as
//   1/2 m (v'^2 - v0^2) = h F.(v0 + v')/2  +  m dv_b.(v0 + v')/2,
// the other forces' share with the same weight the rest of the ledger
// gives them (their work is force times the drift, booked as elastic energy
// and contact dissipation).  Not the kinetic energy removed from v*,
// 1/2 m (v*^2 - v'^2): that differs by h F.dv_b/2, which for a grain held at
// rest (v0 = v' = 0, dv_b = -h F/m) is h^2 F^2/(2m) per half kick booked
// although nothing moved: the jammed-bed leak of issue 13.
// With bottom.mass_weighted = false (Eq. 1 as printed: a force mu_b g per
// grain whatever its mass) the cap is J m_s/m_i instead.
//
// Two other readings of "u_i" for a grain at rest (bottom.law; the paper
// does not say), both sharing the ledger booking above through
// plateDissipation:
//   regularised  F = -mu_b m g v/max(|v|, v_reg): the half kick solved
//                implicitly for v' (unconditionally stable): v' = v*(1 -
//                J/|v*|) when |v*| >= v_reg + J, else v' = v* v_reg/(v_reg + J).
//                A grain under a sub-threshold force F creeps at
//                v = v_reg F/(mu_b m g).
//   kinetic      F = -mu_b m g v/|v| with the direction of v0 (the velocity
//                the kick starts from, as a force loop would evaluate it) and
//                zero when v0 = 0; no cap, so a grain near rest chatters
//                within about J of zero and nothing but its neighbours holds
//                it in place.
#pragma once

#include <cmath>

#include "granular_drag/core/scene.h"

namespace granular_drag {

// The plate's share of a half kick whose velocity went v0 -> v' and whose
// plate part was dv_b: -m dv_b.(v0 + v')/2 (see above).
inline double plateDissipation(double mass, double dbx, double dby, double v0x, double v0y, double vx,
                               double vy) {
  return -0.5 * mass * (dbx * (v0x + vx) + dby * (v0y + vy));
}

// (vx, vy): v* on entry (after the other forces' half kick), v' on return.
// (v0x, v0y): the velocity before the half kick.
inline double bottomFrictionKick(double& vx, double& vy, double J, double mass, double v0x, double v0y) {
  const double v2 = vx * vx + vy * vy;
  if (v2 == 0.0) return 0.0;
  const double v = std::sqrt(v2);
  if (v <= J) {
    // dv_b = -v*, v' = 0
    const double d = 0.5 * mass * (vx * v0x + vy * v0y);
    vx = 0.0;
    vy = 0.0;
    return d;
  }
  // v' = s v*, dv_b = -(1 - s) v*
  const double s = (v - J) / v;
  const double d = 0.5 * mass * (1.0 - s) * (vx * v0x + vy * v0y + s * v2);
  vx *= s;
  vy *= s;
  return d;
}

// The same cap as bottomFrictionKick, written with selects instead of
// branches so that a loop over grains can be vectorised: the same operations
// on the same values, so the same bits (the cases v* = 0, |v*| <= J and
// |v*| > J are computed side by side and one is kept; a -0.0 component of a
// grain at rest is kept as it is, as the branch does).  Ledger = false skips
// the dissipation.
template <bool Ledger>
inline double bottomFrictionKickSelect(double& vx, double& vy, double J, double mass, double v0x,
                                       double v0y) {
  const double v2 = vx * vx + vy * vy;
  const double v = std::sqrt(v2);
  const bool rest = v2 == 0.0;
  const bool stop = v <= J;
  const double s = (v - J) / v;  // inf or NaN at rest: not kept then
  double d = 0.0;
  if constexpr (Ledger) {
    const double p = vx * v0x + vy * v0y;
    const double d_stop = 0.5 * mass * p;
    const double d_slide = 0.5 * mass * (1.0 - s) * (p + s * v2);
    d = rest ? 0.0 : stop ? d_stop : d_slide;
  }
  vx = rest ? vx : stop ? 0.0 : vx * s;
  vy = rest ? vy : stop ? 0.0 : vy * s;
  return d;
}

inline double regularisedFrictionKick(double& vx, double& vy, double J, double v_reg, double mass, double v0x,
                                      double v0y) {
  const double v2 = vx * vx + vy * vy;
  if (v2 == 0.0) return 0.0;
  const double v = std::sqrt(v2);
  const double s = v >= v_reg + J ? (v - J) / v : v_reg / (v_reg + J);
  const double dbx = (s - 1.0) * vx, dby = (s - 1.0) * vy;
  vx *= s;
  vy *= s;
  return plateDissipation(mass, dbx, dby, v0x, v0y, vx, vy);
}

inline double kineticFrictionKick(double& vx, double& vy, double J, double mass, double v0x, double v0y) {
  const double u2 = v0x * v0x + v0y * v0y;
  if (u2 == 0.0) return 0.0;
  const double k = -J / std::sqrt(u2);
  const double dbx = k * v0x, dby = k * v0y;
  vx += dbx;
  vy += dby;
  return plateDissipation(mass, dbx, dby, v0x, v0y, vx, vy);
}

// One grain's plate impulse per bottom.law (J: the speed the plate may take
// in this half kick).
template <BottomLaw Law>
inline double bottomKick(double& vx, double& vy, double J, double v_reg, double mass, double v0x,
                         double v0y) {
  if constexpr (Law == BottomLaw::Static) return bottomFrictionKick(vx, vy, J, mass, v0x, v0y);
  if constexpr (Law == BottomLaw::Regularised)
    return regularisedFrictionKick(vx, vy, J, v_reg, mass, v0x, v0y);
  if constexpr (Law == BottomLaw::Kinetic) return kineticFrictionKick(vx, vy, J, mass, v0x, v0y);
  return 0.0;
}

}  // namespace granular_drag
