// Two-grain collision experiments (see collision.h).
#include "granular_drag/core/collision.h"

#include <cmath>
#include <cstdint>

#include "granular_drag/core/engine.h"

namespace granular_drag {

namespace {
// The approach gap and the time limit of one collision, and its speed in
// meanTangentialRestitution.
constexpr double kGapFraction = 0.1;  // of the smaller diameter
constexpr double kEtSpeed = 0.02;
double collisionTimeLimit(const Scene& sc, double eta_n, double gap, double speed) {
  return 100.0 * collisionTime(sc.contact.kn, eta_n, 0.5) + 10 * gap / speed;
}
}  // namespace

BinaryCollision simulateBinaryCollision(const Scene& base, double d1, double d2, double speed, double angle,
                                        const std::function<bool()>& cancelled) {
  // A tiny scene: particle a is the one grain (diameter d1), particle b is
  // the intruder (diameter d2, free: force mode with no drag, no bottom
  // friction since g = 0), so any size ratio can be studied, grain-intruder
  // included.  dt is the base scene's (dt_fraction of the small-small pair).
  Scene sc = base;
  sc.grains.n = 1;
  sc.grains.size_ratio = 1.0;
  sc.grains.small_fraction = 1.0;
  sc.intruder.diameter = std::max(1.0, d2);
  sc.intruder.mass = d2 * d2;
  sc.phi = 0.06;
  sc.bottom.g = 0.0;
  sc.drag_force = 0.0;
  sc.drive.mode = DriveMode::Force;
  sc.box.aspect = 1.0;
  sc.packing.progress = nullptr;  // the base scene's hook is for its own bed (it may be gone)
  // two particles: more threads would only wait on each other (the base
  // scene's compute.threads = 1024 made the tool's e_t 44 s; results are the
  // same bits for any count)
  sc.compute.threads = 1;
  Engine e(sc);
  State& s = e.mutableState();
  const int a = 1, b = 0;
  s.radius[a] = 0.5 * d1;
  s.radius[b] = 0.5 * d2;
  s.mass[a] = d1 * d1;
  s.mass[b] = d2 * d2;
  for (int i : {a, b}) {
    s.inv_mass[i] = 1.0 / s.mass[i];
    s.inv_inertia[i] = 1.0 / (0.5 * s.mass[i] * s.radius[i] * s.radius[i]);
  }
  // Grain a moves along +x towards b (centre-of-mass frame at rest); the
  // impact parameter sets the angle between the relative velocity and the
  // line of centres at first contact.
  const double R = s.radius[a] + s.radius[b];
  const double gap = kGapFraction * std::min(d1, d2);
  const double ya = 0.0;
  s.x[b] = 0.0;
  s.y[b] = ya;
  s.x[a] = -(R * std::cos(angle) + gap);
  s.y[a] = ya - R * std::sin(angle);
  const double ma = s.mass[a], mb = s.mass[b];
  s.vx[a] = speed * mb / (ma + mb);
  s.vx[b] = -speed * ma / (ma + mb);
  s.vy[a] = s.vy[b] = 0;
  for (int i : {a, b}) s.w[i] = 0;
  e.rebuildAfterEdit();

  const double px0 = ma * s.vx[a] + mb * s.vx[b], py0 = ma * s.vy[a] + mb * s.vy[b];
  const double p_scale = ma * std::fabs(s.vx[a]) + mb * std::fabs(s.vx[b]) + 1e-300;
  // unit normal from b to a, and the relative normal / slip velocities along it
  auto normal = [&](double& nx, double& ny) {
    double dx = s.x[a] - s.x[b], dy = s.y[a] - s.y[b];
    if (dx > 0.5 * s.Lx) dx -= s.Lx;
    if (dx < -0.5 * s.Lx) dx += s.Lx;
    const double r = std::hypot(dx, dy);
    nx = dx / r;
    ny = dy / r;
  };
  auto rel = [&](double nx, double ny, double& vn, double& vt) {
    const double dvx = s.vx[a] - s.vx[b], dvy = s.vy[a] - s.vy[b];
    vn = dvx * nx + dvy * ny;
    vt = -dvx * ny + dvy * nx - (s.radius[a] * s.w[a] + s.radius[b] * s.w[b]);
  };
  double vn0 = 0, vt0 = 0, vn1 = 0, vt1 = 0;
  bool touched = false;
  double t_begin = 0, t_end = 0, max_ov = 0;
  double ov_prev = -gap, t_prev = 0;
  const double max_time = collisionTimeLimit(sc, e.scene().derived.eta_n, gap, speed);
  double nx = 0, ny = 0;
  for (uint64_t k = 1; e.time() < max_time; ++k) {
    if (cancelled && k % 1024 == 0 && cancelled()) {
      const double nan = std::nan("");
      return BinaryCollision{nan, nan, nan, nan, nan};
    }
    normal(nx, ny);
    if (!touched) rel(nx, ny, vn0, vt0);  // velocities just before contact
    e.step(1);
    normal(nx, ny);
    double dx = s.x[b] - s.x[a];
    if (dx < -0.5 * s.Lx) dx += s.Lx;
    const double dist = std::hypot(dx, s.y[b] - s.y[a]);
    const double ov = R - dist;
    // contact begins and ends where the overlap crosses zero (linear
    // interpolation between steps)
    auto crossing = [&] { return t_prev + (e.time() - t_prev) * ov_prev / (ov_prev - ov); };
    if (ov > 0 && !touched) {
      touched = true;
      t_begin = crossing();
    }
    if (touched) max_ov = std::max(max_ov, ov);
    if (touched && ov <= 0) {
      t_end = crossing();
      break;
    }
    ov_prev = ov;
    t_prev = e.time();
  }
  rel(nx, ny, vn1, vt1);
  BinaryCollision r;
  r.e_n = vn0 != 0 ? -vn1 / vn0 : 0.0;
  r.e_t = vt0 != 0 ? -vt1 / vt0 : 0.0;
  r.t_contact = t_end - t_begin;
  r.max_overlap = max_ov;
  const double px1 = ma * s.vx[a] + mb * s.vx[b], py1 = ma * s.vy[a] + mb * s.vy[b];
  r.momentum_error = std::hypot(px1 - px0, py1 - py0) / p_scale;
  return r;
}

}  // namespace granular_drag

namespace granular_drag {

// Impact parameters uniform over the collision cross-section (grains
// arriving ballistically and uniformly, as Eq. 3's model assumes):
// sin(angle) = b/R, b = (k + 1/2)/K.
double meanTangentialRestitution(const Scene& base, double d1, double d2, int K,
                                 const std::function<bool()>& cancelled) {
  double s = 0;
  for (int k = 0; k < K; ++k) {
    const double b = (k + 0.5) / K;
    s += simulateBinaryCollision(base, d1, d2, kEtSpeed, std::asin(b), cancelled).e_t;
    if (std::isnan(s)) return s;
  }
  return s / K;
}

double meanTangentialRestitutionSteps(const Scene& base, double d1, double d2, int K) {
  Scene sc = base;
  sc.derive();
  const double gap = kGapFraction * std::min(d1, d2);
  const double t_c = collisionTime(sc.contact.kn, sc.derived.eta_n, 0.5);  // inf if overdamped
  return K * std::ceil((gap / kEtSpeed + (std::isfinite(t_c) ? 2.0 * t_c : 0.0)) / sc.derived.dt);
}

}  // namespace granular_drag
