// Observables computed from a step's contact records and the state, only
// when a caller asks: the coarse-grained stress field of Eq. 4 and the radial
// stress on the intruder surface, sigma_rr(theta) (Eq. 5).
//
// Sign convention (physics.md): compression positive.  Eq. 4 with
// r_ij = r_i - r_j and F_ij the force on i from j gives a positive contact
// stress for repulsive contacts.
#pragma once

#include <vector>

#include "granular_drag/core/engine.h"

namespace granular_drag {

// Coarse-grained stress of Eq. 4 on a regular grid.
//   sigma_ab(x) = sum_i m_i v_ia v_ib phi(x - r_i)                (kinetic)
//              + sum_contacts r_ij,a F_ij,b phi(x - c_ij)         (contact)
// phi is a Gaussian of width w (exp(-|x|^2/w^2)/(pi w^2)), cut beyond 3w
// (observables.cpp, the deposit window; centred on the point); each
// deposit's weights are normalised over the grid nodes they reach, so the
// grid sum times the cell area equals the total virial exactly (tested).
// The contact term is deposited at the contact point.  Each pair appears
// once with the full r_ij F_ij, i.e. (1/2) sum_i sum_j of Eq. 4.
// Layout: row-major, index = iy * nx + ix, node (ix, iy) at
// (origin_x + (ix + 0.5) cell, origin_y + (iy + 0.5) cell).
struct StressGridSpec {
  double origin_x = 0, origin_y = 0;  // lower-left corner [d]
  double cell = 1.0;                   // [d]
  int nx = 0, ny = 0;
  double kernel_width = 2.0;          // w [d]
  bool intruder_frame = false;        // true: grid origin relative to the intruder centre
  // The whole box, cells of size `cell`.
  static StressGridSpec wholeBox(const State& s, double cell, double kernel_width);
};

struct StressField {
  StressGridSpec spec;
  // contact and kinetic parts, each xx, xy, yx, yy, in kn (2D stress = force/length)
  std::vector<double> c_xx, c_xy, c_yx, c_yy;
  std::vector<double> k_xx, k_xy, k_yx, k_yy;
  int samples = 0;  // snapshots averaged
  void reset(const StressGridSpec& spec);
  // Add one snapshot (the engine's contacts() must be from the current step).
  void accumulate(const Engine& e);
  // Divide by the number of samples (call once, on a copy, to publish).
  StressField averaged() const;
  double integral(const std::vector<double>& f) const;  // sum * cell^2
};

// The total virial of one snapshot: sum over contacts of r_a F_b and over
// particles of m v_a v_b; [xx, xy, yx, yy].  Used to check the grid.
std::array<double, 4> totalContactVirial(const Engine& e);
std::array<double, 4> totalKineticVirial(const Engine& e);

// sigma_rr(theta) on the intruder surface from the contact forces the grains
// exert on it: the inward radial component of each contact force, binned by
// the polar angle of its contact point (theta from +x, in (-pi, pi]), divided
// by the bin's arc length (D/2) dtheta.  Time average over samples.
// Force balance: (D/2) sum_bins sigma_rr cos(theta) dtheta = -F_contact,x.
struct SurfaceStressAccumulator {
  int bins = 36;
  double radius = 0;        // intruder radius D/2, taken at accumulate()
  std::vector<double> sum;  // summed inward contact force per bin
  int samples = 0;
  void reset(int nbins);
  void accumulate(const Engine& e);
  std::vector<double> theta() const;    // bin centres
  std::vector<double> sigmaRR() const;  // averaged [kn]
};

}  // namespace granular_drag
