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
// The kinetic energy removed is returned, so the ledger is exact.
// With bottom.mass_weighted = false (Eq. 1 as printed: a force mu_b g per
// grain whatever its mass) the cap is J m_s/m_i instead.
#pragma once

#include <cmath>

namespace granular_drag {

inline double bottomFrictionKick(double& vx, double& vy, double J, double mass) {
  const double v2 = vx * vx + vy * vy;
  if (v2 == 0.0) return 0.0;
  const double v = std::sqrt(v2);
  if (v <= J) {
    vx = 0.0;
    vy = 0.0;
    return 0.5 * mass * v2;
  }
  const double s = (v - J) / v;
  vx *= s;
  vy *= s;
  return 0.5 * mass * (v2 - (v - J) * (v - J));
}

}  // namespace granular_drag
