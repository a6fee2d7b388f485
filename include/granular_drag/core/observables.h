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
#include "granular_drag/core/huge_pages.h"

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
  double cell = 1.0;                  // [d]
  int nx = 0, ny = 0;
  double kernel_width = 2.0;    // w [d]
  bool intruder_frame = false;  // true: grid origin relative to the intruder centre
  // The whole box, cells of size `cell`.
  static StressGridSpec wholeBox(const State& s, double cell, double kernel_width);
};

// How a StressField is accumulated (the published field is the same up to
// the measured error, docs/PERFORMANCE.md "Stress grid"):
//   kExact  every contact and moving grain is spread over its truncated
//           Gaussian at every snapshot (14 x 14 nodes at the defaults); the
//           reference, and what the coarse arrays hold right after accumulate().
//   kFast   every snapshot deposits each term on a fine grid (spacing
//           delta = h/M <= w/6 within 5 %: M = 3 at the defaults) with
//           quadratic B-spline weights (3 x 3 fine nodes), and the window is smoothed
//           once, in averaged()/averagedInto(), by a separable convolution
//           whose 1D weights are the spline coefficients of the exact
//           deposit's own weights (same truncation, same normalisation over
//           the nodes reached, sampled at the fine nodes and prefiltered).
//           Smoothing is linear, so this is the exact field with each
//           term's kernel interpolated by a quadratic spline between fine
//           nodes: relative error ~0.033 (h / (M w))^3 per axis of one
//           kernel's peak (1.6e-4 at delta = w/6; measured 1.3e-4 of the
//           field's largest value on the paper scene's bed,
//           tests/unit/test_stress_fast.cpp),
//           the integral still exact (each term's weights sum to one).
//           The deposits are batched: each snapshot's terms are appended to
//           buckets by band of fine rows and put on the grid up to 32
//           snapshots at a time (fewer where the batch passes 1 MB, or,
//           for fine grids over 8 MB, the grids' size; and before
//           smoothing), one sweep of the grid per batch (stress_fine.h).
//           Kernels under half a cell (w < h/2) and fine grids above 2^22
//           nodes fall back to kExact (fastActive()).
enum class StressMethod { kExact, kFast };

// The fine grid of kFast (see above); an implementation detail of
// StressField, public only so that StressField stays an aggregate of data.
struct FineStressGrid {
  int M = 0;                 // fine nodes per cell; 0: not built
  int nfx = 0, nfy = 0;      // fine nodes (with margins)
  int pad_x = 0, pad_y = 0;  // fine nodes before the grid's first edge
  double delta = 0;          // fine spacing h / M
  bool periodic = false;     // x periodic over nx cells (the whole box)
  int span = 0;              // coarse nodes a fine node's weights reach (2 rc + 2)
  StressGridSpec built;      // the spec the weights were built for
  double built_lx = 0;       // the box length they were built for
  // per fine node of an axis: the first coarse node reached and `span`
  // normalised weights (the exact deposit's, at the fine node)
  std::vector<int> lo_x, lo_y;
  std::vector<double> w_x, w_y;
  // the x weights by coarse column (the x pass's gather): column ix takes
  // fine columns xg_col[e] with weights xg_w[e], e in xg_start[ix] ..
  // xg_start[ix + 1] - 1, in ascending fine column (nonzero weights only)
  std::vector<int> xg_start, xg_col;
  std::vector<double> xg_w;
  // accumulated raw terms, 4 interleaved components (xx, xy, yx, yy) per
  // fine node, row-major (jy * nfx + jx) * 4
  // (mutable: averagedInto() deposits the snapshots still batched first)
  // (huge pages where the kernel gives them: huge_pages.h)
  mutable std::vector<double, HugePageAllocator<double>> contact, kinetic;
  size_t c_off = 0, k_off = 0;  // first accumulated double of each: 64-byte aligned
  double* contactAcc() const { return contact.data() + c_off; }
  double* kineticAcc() const { return kinetic.data() + k_off; }
  mutable std::vector<double> rows;  // smoothing scratch: ny x nfx x 4
  // per fine row of each accumulator: written since it was last all zero
  // (flushBatch marks a band's rows; the smoothing reads only these, and
  // zeroing the accumulator for a new window clears only these)
  mutable std::vector<char> used_c, used_k;
  mutable std::vector<const double*> y_src;  // and one coarse row's fine rows and their weights
  mutable std::vector<double> y_w;
  // snapshots whose terms are not yet on the grid: one bucket per key =
  // 2 band + part (band: 8 fine rows; part 0 contact, 1 kinetic), each term
  // fx, fy, tensor (6 doubles), appended in snapshot order.  The buckets
  // are regions of one arena (huge pages where given): bucket q starts at
  // bucket_off[q] and holds bucket_cap[q] doubles, bucket_len[q] of them in
  // use (sized once for a batch, grown only if a bucket fills up)
  mutable std::vector<double, HugePageAllocator<double>> arena;
  std::vector<size_t> bucket_off, bucket_cap;
  mutable std::vector<size_t> bucket_len;
  std::vector<double*> bucket_ptr;  // scratch of a snapshot's pass: each bucket's next slot and end
  mutable int batched = 0;          // snapshots in the buckets, not yet on the grid
};

struct StressField {
  StressGridSpec spec;
  // contact and kinetic parts, each xx, xy, yx, yy, in kn (2D stress = force/length)
  std::vector<double> c_xx, c_xy, c_yx, c_yy;
  std::vector<double> k_xx, k_xy, k_yx, k_yy;
  int samples = 0;  // snapshots averaged
  StressMethod method = StressMethod::kExact;
  FineStressGrid fine;  // kFast's accumulator (empty in kExact and in averaged copies)
  // Zero the field for `spec` (keeps `method`; buffers are reused when the
  // spec is unchanged, so a reset per window allocates nothing).
  void reset(const StressGridSpec& spec);
  void reset(const StressGridSpec& spec, StressMethod m);
  // Add one snapshot (the engine's contacts() must be from the current step).
  // kFast: the coarse arrays stay zero until averaged()/averagedInto().
  void accumulate(const Engine& e);
  // Divide by the number of samples (call once, on a copy, to publish).
  // kFast: smooths the fine grid into the coarse arrays of the result.
  StressField averaged() const;
  // The same into `out`, reusing its buffers (out.fine is left empty).
  void averagedInto(StressField& out) const;
  // averagedInto(out), then reset(spec) for the next window: the same
  // result, with kFast's fine rows zeroed as the smoothing finishes with
  // them (in cache) instead of in a sweep of the whole grid.
  void closeWindowInto(StressField& out);
  // Whether kFast is in effect (method kFast and the kernel resolved).
  bool fastActive() const;
  double integral(const std::vector<double>& f) const;  // sum * cell^2

 private:
  void averageInto(StressField& out, bool consume) const;
};

// About the multiply-adds a StressField of method m on spec g takes, for a
// caller's work estimate (the tool's limit): one snapshot of `terms`
// contacts and moving grains, and one published window.  kFast: 3 x 3 fine
// nodes of 4 components a term, and the separable smoothing of both fine
// grids; kExact (or kFast where it falls back): (2 rc + 2)^2 nodes a term.
struct StressCost {
  double per_snapshot = 0, per_window = 0;
};
StressCost stressCost(const StressGridSpec& g, StressMethod m, double terms);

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
