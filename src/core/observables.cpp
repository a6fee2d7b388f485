// Stress observables (Eq. 4, Eq. 5).  See observables.h.
//
// Here: the exact per-term Gaussian deposit (the reference) with the window
// arithmetic axisWeights that the fast method shares (stress_fine.h),
// StressField's life cycle, the virials and sigma_rr(theta).  The fast
// method's fine grid is in stress_fine.cpp, its batch in stress_batch.cpp.
#include "granular_drag/core/observables.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "stress_fine.h"

namespace granular_drag {

StressGridSpec StressGridSpec::wholeBox(const State& s, double cell, double kernel_width) {
  StressGridSpec g;
  g.cell = cell;
  g.kernel_width = kernel_width;
  g.nx = std::max(1, static_cast<int>(std::lround(s.Lx / cell)));
  g.cell = s.Lx / g.nx;  // whole cells across the periodic direction
  g.ny = std::max(1, static_cast<int>(std::ceil(s.Ly / g.cell)));
  g.origin_x = -0.5 * s.Lx;
  g.origin_y = -0.5 * g.ny * g.cell;
  return g;
}

namespace stress_detail {

// The Gaussian exp(-u^2/w^2) of one axis at the window's nodes (node q at
// origin + (q + 1/2) h), divided by its value at the node q0 nearest p (the
// deposit is normalised afterwards, so a common factor is free).  By
// recurrence outward from q0 (2 exp per axis and one shared, instead of one
// per node; exp was most of the deposit's cost): with u_q = u_0 + (q - q0) h,
//   G_{q+1}/G_q = exp(-(2 u_q h + h^2)/w^2),  each ratio times exp(-2h^2/w^2)
// for the next, and the mirror image to the left.  Outward from the nearest
// node (|u_0| <= h/2) every ratio is <= 1, so nothing overflows, and that
// node keeps weight 1 however narrow the kernel against the cell (w << h:
// the deposit falls on the nearest node instead of vanishing or turning
// NaN).  Relative rounding ~ rc * 1e-16.  Fills g[0 .. 2rc+1], returns the
// index of the window's first node.
int axisWeights(double p, double origin, double h, double inv_w2, double step2, int rc, double* g) {
  const double f = (p - origin) / h - 0.5;
  const int qa = static_cast<int>(std::floor(f));  // the bracket's left node
  const int lo = qa - rc, span = 2 * rc + 2;
  const int m = f - qa <= 0.5 ? rc : rc + 1;          // the nearest node, in the window
  const double u0 = origin + (lo + m + 0.5) * h - p;  // in [-h/2, h/2]
  g[m] = 1.0;
  double gq = 1.0, r = std::exp(-(2.0 * u0 * h + h * h) * inv_w2);
  for (int q = m + 1; q < span; ++q) {
    gq *= r;
    r *= step2;
    g[q] = gq;
  }
  gq = 1.0;
  r = std::exp(-(h * h - 2.0 * u0 * h) * inv_w2);
  for (int q = m - 1; q >= 0; --q) {
    gq *= r;
    r *= step2;
    g[q] = gq;
  }
  return lo;
}

}  // namespace stress_detail

using namespace stress_detail;  // the window and the fine grid (stress_fine.h)

namespace {

// Deposits the tensor (a, b, c, d) = (xx, xy, yx, yy) at point (px, py) with a
// normalised Gaussian truncated to the window (>= 3w each way, see above).
// The kernel is separable, exp(-dx^2/w^2) exp(-dy^2/w^2), so a deposit
// costs 5 exponentials for (2 rc + 2)^2 nodes;
// weights are normalised over the nodes they reach, so the grid sum of every
// deposit is exact.  Periodic in x when the grid spans the box.
struct Depositor {
  const StressGridSpec& g;
  bool periodic;
  double ox, oy;  // grid origin in the frame used
  void operator()(double px, double py, double a, double b, double c, double d, std::vector<double>& xx,
                  std::vector<double>& xy, std::vector<double>& yx, std::vector<double>& yy) const {
    const double w = g.kernel_width, h = g.cell;
    const double inv_w2 = 1.0 / (w * w);
    const int rc = std::min(kMaxHalf, static_cast<int>(std::ceil(3.0 * w / h)));
    const int span = 2 * rc + 2;
    const double step2 = std::exp(-2.0 * h * h * inv_w2);
    double wx[kMaxSpan], wy[kMaxSpan];
    int ixs[kMaxSpan];
    const int ix0 = axisWeights(px, ox, h, inv_w2, step2, rc, wx);
    const int iy0 = axisWeights(py, oy, h, inv_w2, step2, rc, wy);
    double sx = 0, sy = 0;
    for (int q = 0; q < span; ++q) {
      int ix = ix0 + q;
      if (periodic) ix = ((ix % g.nx) + g.nx) % g.nx;
      const bool in = periodic || (ix >= 0 && ix < g.nx);
      if (!in) wx[q] = 0.0;
      ixs[q] = in ? ix : 0;
      sx += wx[q];
      const int iy = iy0 + q;
      if (iy < 0 || iy >= g.ny) wy[q] = 0.0;
      sy += wy[q];
    }
    if (sx <= 0 || sy <= 0) return;  // point outside the grid
    const double norm = 1.0 / (sx * sy * h * h);
    // Fast path: the x window lies inside the grid without wrapping, so a
    // row of the window is contiguous in memory and the four updates are
    // unit-stride loops the compiler vectorises (same sums, same order).
    const bool contiguous = ix0 >= 0 && ix0 + span <= g.nx;
    for (int qy = 0; qy < span; ++qy) {
      if (wy[qy] == 0.0) continue;
      const size_t row = static_cast<size_t>(iy0 + qy) * g.nx;
      const double fyw = wy[qy] * norm;
      if (contiguous) {
        double* __restrict pxx = xx.data() + row + ix0;
        double* __restrict pxy = xy.data() + row + ix0;
        double* __restrict pyx = yx.data() + row + ix0;
        double* __restrict pyy = yy.data() + row + ix0;
        for (int qx = 0; qx < span; ++qx) {
          const double f = wx[qx] * fyw;
          pxx[qx] += f * a;
          pxy[qx] += f * b;
          pyx[qx] += f * c;
          pyy[qx] += f * d;
        }
        continue;
      }
      for (int qx = 0; qx < span; ++qx) {
        const double f = wx[qx] * fyw;
        const size_t k = row + ixs[qx];
        xx[k] += f * a;
        xy[k] += f * b;
        yx[k] += f * c;
        yy[k] += f * d;
      }
    }
  }
};

}  // namespace

void StressField::reset(const StressGridSpec& sp) {
  spec = sp;
  const size_t n = static_cast<size_t>(sp.nx) * sp.ny;
  for (auto* v : {&c_xx, &c_xy, &c_yx, &c_yy, &k_xx, &k_xy, &k_yx, &k_yy}) v->assign(n, 0.0);
  samples = 0;
  if (fine.M > 0) {
    if (fastActive() && sameSpec(fine.built, sp)) {
      clearFine(fine);  // the rows written since the grid was last zero
      std::fill(fine.bucket_len.begin(), fine.bucket_len.end(), size_t{0});
      fine.batched = 0;
    } else {
      fine = FineStressGrid{};  // rebuilt at the next accumulate()
    }
  }
}

void StressField::reset(const StressGridSpec& sp, StressMethod m) {
  method = m;
  reset(sp);
}

namespace {
// The deposit window's half width in cells (axisWeights), and the fine
// grid's nodes (0: the fast method does not apply: the exact deposit).
int halfWindow(const StressGridSpec& g) {
  return std::min(kMaxHalf, static_cast<int>(std::ceil(3.0 * g.kernel_width / g.cell)));
}
double fineNodes(const StressGridSpec& g) {
  const int M = fineFactor(g);
  if (M == 0) return 0;
  const size_t margin = static_cast<size_t>((halfWindow(g) + 1) * M + 3);
  const size_t n =
      (static_cast<size_t>(g.nx) * M + 2 * margin + 1) * (static_cast<size_t>(g.ny) * M + 2 * margin + 1);
  return n <= kMaxFineNodes ? static_cast<double>(n) : 0;
}
}  // namespace

bool StressField::fastActive() const { return method == StressMethod::kFast && fineNodes(spec) > 0; }

StressCost stressCost(const StressGridSpec& g, StressMethod m, double terms) {
  const double span = 2.0 * halfWindow(g) + 2, cells = static_cast<double>(g.nx) * g.ny;
  const double fine = m == StressMethod::kFast ? fineNodes(g) : 0;
  StressCost c;
  if (fine > 0) {
    // the x pass reaches span coarse columns from every fine node, the y pass
    // span M fine rows into every coarse node; both grids, 4 components
    c.per_snapshot = terms * 9 * 4;
    c.per_window = 2 * 4 * span * (fine + cells * fineFactor(g));
  } else {
    c.per_snapshot = terms * span * span * 4;
    c.per_window = cells * 8;
  }
  return c;
}

void StressField::accumulate(const Engine& e) {
  const State& s = e.state();
  const StressGridSpec& g = spec;
  double ox = g.origin_x, oy = g.origin_y;
  if (g.intruder_frame) {
    ox += s.x[0];
    oy += s.y[0];
  }
  const bool periodic = !g.intruder_frame && std::fabs(g.nx * g.cell - s.Lx) < 1e-9 * s.Lx;
  if (fastActive()) {
    // one pass: each term onto 3 x 3 fine nodes, in grid-local coordinates
    prepareFine(fine, g, periodic, s.Lx);
    depositSnapshot(fine, e, g, ox, oy);
    if (batchFull(fine)) flushBatch(fine, fine.contactAcc(), fine.kineticAcc());
    ++samples;
    return;
  }
  Depositor dep{g, periodic, ox, oy};
  auto local = [&](double px) {
    // bring px to the grid's periodic image nearest its centre
    if (!g.intruder_frame) return px;
    return ox + 0.5 * g.nx * g.cell + wrapDx(px - (ox + 0.5 * g.nx * g.cell), s.Lx);
  };
  for (const ContactRecord& c : e.contacts())
    dep(local(c.cx), c.cy, c.rx * c.fx, c.rx * c.fy, c.ry * c.fx, c.ry * c.fy, c_xx, c_xy, c_yx, c_yy);
  for (int i = 0; i < s.mobileEnd(); ++i) {
    const double m = s.mass[i], vx = s.vx[i], vy = s.vy[i];
    if (vx == 0.0 && vy == 0.0) continue;
    dep(local(s.x[i]), s.y[i], m * vx * vx, m * vx * vy, m * vy * vx, m * vy * vy, k_xx, k_xy, k_yx, k_yy);
  }
  ++samples;
}

void StressField::averagedInto(StressField& out) const { averageInto(out, false); }

void StressField::closeWindowInto(StressField& out) {
  averageInto(out, true);
  reset(spec);
}

void StressField::averageInto(StressField& out, bool consume) const {
  out.spec = spec;
  out.method = method;
  out.samples = 1;
  out.fine = FineStressGrid{};
  const double inv = samples > 0 ? 1.0 / samples : 1.0;
  const size_t n = static_cast<size_t>(spec.nx) * spec.ny;
  std::vector<double>* oc[4] = {&out.c_xx, &out.c_xy, &out.c_yx, &out.c_yy};
  std::vector<double>* ok[4] = {&out.k_xx, &out.k_xy, &out.k_yx, &out.k_yy};
  for (auto* v : oc) v->resize(n);
  for (auto* v : ok) v->resize(n);
  if (fastActive() && fine.M > 0) {
    flushBatch(fine, fine.contactAcc(), fine.kineticAcc());  // the snapshots not yet on the grid
    smoothFine(fine, spec, fine.contactAcc(), fine.used_c, inv, oc, consume);  // fine.rows is the scratch
    smoothFine(fine, spec, fine.kineticAcc(), fine.used_k, inv, ok, consume);
    return;
  }
  const std::vector<double>* ic[4] = {&c_xx, &c_xy, &c_yx, &c_yy};
  const std::vector<double>* ik[4] = {&k_xx, &k_xy, &k_yx, &k_yy};
  for (int a = 0; a < 4; ++a) {
    for (size_t k = 0; k < n; ++k) (*oc[a])[k] = (*ic[a])[k] * inv;
    for (size_t k = 0; k < n; ++k) (*ok[a])[k] = (*ik[a])[k] * inv;
  }
}

StressField StressField::averaged() const {
  StressField out;
  averagedInto(out);
  return out;
}

double StressField::integral(const std::vector<double>& f) const {
  double s = 0;
  for (double x : f) s += x;
  return s * spec.cell * spec.cell;
}

std::array<double, 4> totalContactVirial(const Engine& e) {
  std::array<double, 4> v{0, 0, 0, 0};
  for (const ContactRecord& c : e.contacts()) {
    v[0] += c.rx * c.fx;
    v[1] += c.rx * c.fy;
    v[2] += c.ry * c.fx;
    v[3] += c.ry * c.fy;
  }
  return v;
}

std::array<double, 4> totalKineticVirial(const Engine& e) {
  const State& s = e.state();
  std::array<double, 4> v{0, 0, 0, 0};
  for (int i = 0; i < s.mobileEnd(); ++i) {
    v[0] += s.mass[i] * s.vx[i] * s.vx[i];
    v[1] += s.mass[i] * s.vx[i] * s.vy[i];
    v[2] += s.mass[i] * s.vy[i] * s.vx[i];
    v[3] += s.mass[i] * s.vy[i] * s.vy[i];
  }
  return v;
}

void SurfaceStressAccumulator::reset(int nbins) {
  bins = nbins;
  sum.assign(nbins, 0.0);
  samples = 0;
}

void SurfaceStressAccumulator::accumulate(const Engine& e) {
  const State& s = e.state();
  // The intruder is particle 0, always i in its pairs, and every kernel
  // records in row order (test Kernels.EveryKernelRecordsInRowOrder...):
  // its contacts are the records' prefix; the scan stops after it.
  for (const ContactRecord& c : e.contacts()) {
    if (c.i != 0) break;
    // outward normal of the intruder at the contact: n = (r_0 - r_j)/|.| points
    // into the intruder, so -n is outward; the grain pushes along +n.
    const double r = std::sqrt(c.rx * c.rx + c.ry * c.ry);
    const double nx = c.rx / r, ny = c.ry / r;
    const double theta = std::atan2(-ny, -nx);    // polar angle of the contact point
    const double inward = c.fx * nx + c.fy * ny;  // compression positive
    int b = static_cast<int>(std::floor((theta + M_PI) / (2 * M_PI) * bins));
    b = std::min(std::max(b, 0), bins - 1);
    sum[b] += inward;
  }
  radius = s.radius[0];
  ++samples;
}

std::vector<double> SurfaceStressAccumulator::theta() const {
  std::vector<double> t(bins);
  for (int b = 0; b < bins; ++b) t[b] = -M_PI + (b + 0.5) * 2 * M_PI / bins;
  return t;
}

std::vector<double> SurfaceStressAccumulator::sigmaRR() const {
  std::vector<double> out(bins, 0.0);
  if (samples == 0) return out;
  const double arc = radius * 2 * M_PI / bins;  // (D/2) dtheta
  for (int b = 0; b < bins; ++b) out[b] = sum[b] / (samples * arc);
  return out;
}

}  // namespace granular_drag
