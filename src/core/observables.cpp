// Stress observables (Eq. 4, Eq. 5).  See observables.h.
#include "granular_drag/core/observables.h"

#include <algorithm>
#include <cmath>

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

void StressField::reset(const StressGridSpec& sp) {
  spec = sp;
  const size_t n = static_cast<size_t>(sp.nx) * sp.ny;
  for (auto* v : {&c_xx, &c_xy, &c_yx, &c_yy, &k_xx, &k_xy, &k_yx, &k_yy}) v->assign(n, 0.0);
  samples = 0;
}

namespace {

// Deposits the tensor (a, b, c, d) = (xx, xy, yx, yy) at point (px, py) with a
// normalised Gaussian truncated to the square |dx|, |dy| <= 3w.  The kernel is
// separable, exp(-dx^2/w^2) exp(-dy^2/w^2), so a deposit costs 2(2k+1)
// exponentials for (2k+1)^2 nodes; weights are normalised over the nodes they
// reach, so the grid sum of every deposit is exact.  Periodic in x when the
// grid spans the box.
struct Depositor {
  const StressGridSpec& g;
  bool periodic;
  double ox, oy;  // grid origin in the frame used
  void operator()(double px, double py, double a, double b, double c, double d, std::vector<double>& xx,
                  std::vector<double>& xy, std::vector<double>& yx, std::vector<double>& yy) const {
    const double w = g.kernel_width;
    const int rc = static_cast<int>(std::ceil(3.0 * w / g.cell));
    constexpr int kMax = 128;
    const int span = std::min(2 * rc + 2, kMax);
    const double fx = (px - ox) / g.cell - 0.5, fy = (py - oy) / g.cell - 0.5;
    const int ix0 = static_cast<int>(std::floor(fx)) - rc, iy0 = static_cast<int>(std::floor(fy)) - rc;
    double wx[kMax], wy[kMax];
    int ixs[kMax];
    const double inv_w2 = 1.0 / (w * w);
    // The Gaussian at equally spaced cell centres by recurrence (3 exp per
    // axis instead of one per cell; exp was most of the deposit's cost):
    // with u_q = u_0 + q h,  G_{q+1} = G_q r_q,  r_q = exp(-(2 u_q h + h^2)/w^2),
    // r_{q+1} = r_q exp(-2 h^2/w^2).  Relative rounding ~span * 1e-16.
    const double h = g.cell;
    const double step2 = std::exp(-2.0 * h * h * inv_w2);
    const double ux0 = ox + (ix0 + 0.5) * h - px, uy0 = oy + (iy0 + 0.5) * h - py;
    double gx = std::exp(-ux0 * ux0 * inv_w2), rx = std::exp(-(2.0 * ux0 * h + h * h) * inv_w2);
    double gy = std::exp(-uy0 * uy0 * inv_w2), ry = std::exp(-(2.0 * uy0 * h + h * h) * inv_w2);
    double sx = 0, sy = 0;
    for (int q = 0; q < span; ++q) {
      int ix = ix0 + q;
      if (periodic) ix = ((ix % g.nx) + g.nx) % g.nx;
      const bool in = periodic || (ix >= 0 && ix < g.nx);
      wx[q] = in ? gx : 0.0;
      ixs[q] = in ? ix : 0;
      sx += wx[q];
      gx *= rx;
      rx *= step2;
      const int iy = iy0 + q;
      wy[q] = (iy >= 0 && iy < g.ny) ? gy : 0.0;
      sy += wy[q];
      gy *= ry;
      ry *= step2;
    }
    if (sx <= 0 || sy <= 0) return;  // point outside the grid
    const double norm = 1.0 / (sx * sy * g.cell * g.cell);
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

void StressField::accumulate(const Engine& e) {
  const State& s = e.state();
  const StressGridSpec& g = spec;
  double ox = g.origin_x, oy = g.origin_y;
  if (g.intruder_frame) {
    ox += s.x[0];
    oy += s.y[0];
  }
  const bool periodic = !g.intruder_frame && std::fabs(g.nx * g.cell - s.Lx) < 1e-9 * s.Lx;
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

StressField StressField::averaged() const {
  StressField out = *this;
  if (samples > 0) {
    const double inv = 1.0 / samples;
    for (auto* v : {&out.c_xx, &out.c_xy, &out.c_yx, &out.c_yy, &out.k_xx, &out.k_xy, &out.k_yx, &out.k_yy})
      for (double& x : *v) x *= inv;
  }
  out.samples = 1;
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
  for (const ContactRecord& c : e.contacts()) {
    if (c.i != 0) continue;  // the intruder is always i = 0 in its pairs
    // outward normal of the intruder at the contact: n = (r_0 - r_j)/|.| points
    // into the intruder, so -n is outward; the grain pushes along +n.
    const double r = std::sqrt(c.rx * c.rx + c.ry * c.ry);
    const double nx = c.rx / r, ny = c.ry / r;
    const double theta = std::atan2(-ny, -nx);  // polar angle of the contact point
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
