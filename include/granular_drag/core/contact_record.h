// The contact record of a touching pair (for the stress observables): the
// force on i, the separation, and the contact point on i's surface, wrapped.
// One function for every force kernel (forces.cpp, forces_vector.cpp), so a
// record is the same bits whichever kernel took it.
// The unit normal (nx, ny) = (dx, dy) / r: the serial kernel passes the one
// evaluatePair computed (the same bits: dx * (1 / sqrt(r2))), saving a sqrt
// and a division per recorded contact; the other kernels compute it.
#pragma once

#include "granular_drag/core/engine.h"
#include "granular_drag/core/pairs.h"

namespace granular_drag {

// The contact point on i's surface, x wrapped into [-Lx/2, Lx/2), as
// selects (the vectorised kernel's record pass computes it per lane).
inline void contactPoint(double xi, double yi, double ai, double nx, double ny, double Lx, double& cx,
                         double& cy) {
  const double c = xi - ai * nx;
  const double c1 = c >= 0.5 * Lx ? c - Lx : c;
  cx = c1 < -0.5 * Lx ? c1 + Lx : c1;
  cy = yi - ai * ny;
}

inline ContactRecord contactRecord(const ListPair& p, double nx, double ny, double fx, double fy, double xi,
                                   double yi, double ai, double Lx) {
  double cx, cy;
  contactPoint(xi, yi, ai, nx, ny, Lx, cx, cy);
  return {p.i, p.j, fx, fy, p.dx, p.dy, cx, cy};
}

}  // namespace granular_drag
