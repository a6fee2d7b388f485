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
#pragma once

#include <cmath>

namespace granular_drag {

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

}  // namespace granular_drag
