// Scene validation and derived quantities.  The ranges below are the single
// source of truth; README.md's parameter table quotes them.
#include "granular_drag/core/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

namespace granular_drag {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

// Checks lo <(=) v <(=) hi; the message names key, value and range.
void checkRange(const char* key, double v, double lo, double hi, bool lo_open = false,
                bool hi_open = false) {
  bool ok = std::isfinite(v) && (lo_open ? v > lo : v >= lo) && (hi_open ? v < hi : v <= hi);
  if (!ok) {
    std::ostringstream o;
    o << key << " = " << fmt(v) << " is out of range: valid " << (lo_open ? "(" : "[") << fmt(lo)
      << ", " << fmt(hi) << (hi_open ? ")" : "]");
    throw SceneError(o.str());
  }
}

}  // namespace

const char* toString(DriveMode m) {
  switch (m) {
    case DriveMode::Force: return "force";
    case DriveMode::Velocity: return "velocity";
    case DriveMode::Held: return "held";
  }
  return "?";
}

DriveMode driveModeFromString(const std::string& s) {
  if (s == "force") return DriveMode::Force;
  if (s == "velocity") return DriveMode::Velocity;
  if (s == "held") return DriveMode::Held;
  throw SceneError("drive.mode = '" + s + "' is not valid: one of force, velocity, held");
}

// Linear spring-dashpot, dashpot force eta v_n, effective mass m_eff
// (physics.md, "Linear spring-dashpot facts"):
//   omega = sqrt(kn/m_eff - gamma^2), gamma = eta/(2 m_eff), t_c = pi/omega,
//   e_n(linear) = exp(-gamma t_c).
// With no attraction (F_n clamped at 0) the force vanishes before the overlap
// does, at omega t_f = pi - atan(eta omega / (kn - eta gamma)), and the grains
// leave with
//   e_n = exp(-gamma t_f) |cos(omega t_f) - (gamma/omega) sin(omega t_f)|,
// slightly above the linear value (Schwager & Poeschel, PRE 75, 051304 (2007)).
// The engine uses the clamped law, so the clamped forms are the model's own
// closed forms; e_n given in a scene means this, the actual restitution.
double collisionTime(double kn, double eta, double m_eff) {
  double w2 = kn / m_eff - (eta / (2 * m_eff)) * (eta / (2 * m_eff));
  if (w2 <= 0) return std::numeric_limits<double>::infinity();
  return kPi / std::sqrt(w2);
}

double restitutionLinear(double kn, double eta, double m_eff) {
  double tc = collisionTime(kn, eta, m_eff);
  if (!std::isfinite(tc)) return 0.0;
  return std::exp(-eta * tc / (2 * m_eff));
}

namespace {
struct Clamped {
  double e, t_contact;
};
Clamped clampedCollision(double kn, double eta, double m_eff) {
  const double g = eta / (2 * m_eff);
  const double w2 = kn / m_eff - g * g;
  if (w2 <= 0) return {0.0, std::numeric_limits<double>::infinity()};
  const double w = std::sqrt(w2);
  const double tf = (kPi - std::atan2(eta * w, kn - eta * g)) / w;
  const double vel = std::exp(-g * tf) * (std::cos(w * tf) - g / w * std::sin(w * tf));  // delta'/v0
  const double ov = std::exp(-g * tf) * std::sin(w * tf) / w;                             // delta/v0
  const double e = std::fabs(vel);
  return {e, e > 0 ? tf + ov / e : std::numeric_limits<double>::infinity()};
}
}  // namespace

double restitution(double kn, double eta, double m_eff) { return clampedCollision(kn, eta, m_eff).e; }
double contactDuration(double kn, double eta, double m_eff) {
  return clampedCollision(kn, eta, m_eff).t_contact;
}

// Inverse of restitution() by bisection (monotonic in eta).
double etaFromRestitution(double kn, double e, double m_eff) {
  if (e >= 1.0) return 0.0;
  double lo = 0, hi = 2 * std::sqrt(kn * m_eff);  // critical damping
  for (int it = 0; it < 200; ++it) {
    double mid = 0.5 * (lo + hi);
    if (restitution(kn, mid, m_eff) > e) lo = mid;
    else hi = mid;
  }
  return 0.5 * (lo + hi);
}

void Scene::validate() const {
  checkRange("phi", phi, 0.05, 0.84, true, false);
  checkRange("drag_force", drag_force, -10.0, 10.0);
  checkRange("dt_fraction", dt_fraction, 0.0, 0.1, true, false);  // unstable from 0.14 (docs/STABILITY.md)
  checkRange("grains.n", grains.n, 1, 20000000);
  checkRange("grains.size_ratio", grains.size_ratio, 1.0, 3.0);
  checkRange("grains.small_fraction", grains.small_fraction, 0.0, 1.0);
  checkRange("intruder.diameter", intruder.diameter, 1.0, 100.0);
  if (intruder.mass >= 0 || !std::isfinite(intruder.mass))
    checkRange("intruder.mass", intruder.mass, 0.0, 1e9, true, false);
  checkRange("contact.kn", contact.kn, 0.0, 1e6, true, false);
  checkRange("contact.kt", contact.kt, 0.0, 1e6, true, false);
  // dt is set by kn; a stiffer tangential spring is unstable (docs/STABILITY.md)
  checkRange("contact.kt", contact.kt, 0.0, 2.0 * contact.kn, true, false);
  if (contact.eta_n >= 0 || !std::isfinite(contact.eta_n)) {
    checkRange("contact.eta_n", contact.eta_n, 0.0, 1e6);
  } else {
    checkRange("contact.e_n", contact.e_n, 0.0, 1.0, true, false);
  }
  if (contact.eta_t >= 0 || !std::isfinite(contact.eta_t))
    checkRange("contact.eta_t", contact.eta_t, 0.0, 1e6);
  checkRange("contact.mu", contact.mu, 0.0, 10.0);
  checkRange("bottom.mu_b", bottom.mu_b, 0.0, 10.0);
  checkRange("bottom.g", bottom.g, 0.0, 1.0);
  checkRange("box.aspect", box.aspect, 0.1, 20.0);
  checkRange("walls.diameter", walls.diameter, 0.2, 5.0);
  checkRange("walls.spacing", walls.spacing, 0.5 * walls.diameter, walls.diameter);
  checkRange("neighbor.skin", neighbor.skin, 0.0, 2.0, true, false);
  checkRange("drive.velocity", drive.velocity, -10.0, 10.0);
  checkRange("compute.threads", compute.threads, 1, 1024);
  checkRange("sleep.velocity", sleep.velocity, 0.0, 1.0);
  checkRange("sleep.time", sleep.time, 0.0, 1e6);
  checkRange("health.max_overlap", health.max_overlap, 0.0, 2.0, true, false);
  checkRange("health.max_energy_residual", health.max_energy_residual, 0.0, 10.0, true, false);
  checkRange("health.check_interval", health.check_interval, 1, 1e9);
  checkRange("packing.max_overlap", packing.max_overlap, 0.0, 1e-2, true, false);
  checkRange("packing.max_iterations", packing.max_iterations, 100, 1e8);
}

void Scene::derive() {
  validate();
  Derived& g = derived;
  g.d_small = 1.0;
  g.d_large = grains.size_ratio;
  g.m_small = 1.0;  // equal areal density: m ~ d^2
  g.m_large = grains.size_ratio * grains.size_ratio;
  g.intruder_mass = intruder.mass > 0 ? intruder.mass : intruder.diameter * intruder.diameter;
  g.n_small = static_cast<int>(std::lround(grains.small_fraction * grains.n));
  g.n_large = grains.n - g.n_small;

  // Reference pair for e_n: small-small.
  const double m_ss = 0.5 * g.m_small;
  g.eta_n = contact.eta_n >= 0 ? contact.eta_n : etaFromRestitution(contact.kn, contact.e_n, m_ss);
  g.eta_t = contact.eta_t >= 0 ? contact.eta_t : g.eta_n;

  // Box from phi.  phi counts grains and the intruder; the area is the box
  // Lx*Ly less the halves of the wall disks that stick into it (their centres
  // lie on y = +-Ly/2).  With n_w = Lx/s wall disks per side:
  //   phi (Lx Ly - Lx c) = A,  c = pi d_w^2 / (4 s).
  const double A = kPi / 4 *
                   (g.n_small * g.d_small * g.d_small + g.n_large * g.d_large * g.d_large +
                    intruder.diameter * intruder.diameter);
  const double dw = walls.diameter;
  double c = kPi * dw * dw / (4 * walls.spacing);
  double a = box.aspect;
  double Ly = (a * c + std::sqrt(a * a * c * c + 4 * a * A / phi)) / (2 * a);
  double Lx = a * Ly;
  g.n_wall_per_side = std::max(3, static_cast<int>(std::lround(Lx / walls.spacing)));
  g.wall_spacing = Lx / g.n_wall_per_side;
  c = kPi * dw * dw / (4 * g.wall_spacing);
  Ly = A / (phi * Lx) + c;  // exact phi for this Lx
  g.Lx = Lx;
  g.Ly = Ly;
  g.free_area = Lx * Ly - Lx * c;

  // The box must hold the intruder with room around it, and the minimum
  // image must be unique for the largest cut-off.
  const double cut = intruder.diameter / 2 + g.d_large / 2 + neighbor.skin;
  if (Lx < 2 * cut + g.d_large) {
    throw SceneError("box: Lx = " + fmt(Lx) + " d is too small for an intruder of diameter " +
                     fmt(intruder.diameter) + " (needs Lx > " + fmt(2 * cut + g.d_large) +
                     "): raise grains.n or box.aspect");
  }
  if (Ly < intruder.diameter + 2 * g.d_large + dw) {
    throw SceneError("box: Ly = " + fmt(Ly) + " d leaves no room for the intruder between the walls (needs Ly > " +
                     fmt(intruder.diameter + 2 * g.d_large + dw) + "): raise grains.n or lower box.aspect");
  }

  g.t_c_min = std::numeric_limits<double>::infinity();
  for (const auto& p : pairTypes()) {
    double tc = p.t_c;
    // An overdamped pair still has the spring's time scale.
    if (!std::isfinite(tc)) tc = kPi * std::sqrt(p.m_eff / contact.kn);
    g.t_c_min = std::min(g.t_c_min, tc);
  }
  g.dt = dt_fraction * g.t_c_min;
  // Explicit dashpot stability for the lightest pair: measured stable up to
  // dt = 0.27 m_eff/(2 eta) and unstable from 0.36 (docs/STABILITY.md); the
  // bound keeps a margin: dt <= 0.15 m_eff / max(eta_n, eta_t).
  const double eta_max = std::max(g.eta_n, g.eta_t);
  if (eta_max > 0 && g.dt > 0.15 * m_ss / eta_max) {
    throw SceneError("dt = " + fmt(g.dt) + " exceeds the dashpot stability limit 0.15 m_eff/max(eta_n, eta_t) = " +
                     fmt(0.15 * m_ss / eta_max) + ": lower dt_fraction to at most " +
                     fmt(dt_fraction * 0.15 * m_ss / eta_max / g.dt) + ", or raise contact.e_n / lower contact.eta_t");
  }
}

std::vector<Scene::PairType> Scene::pairTypes() const {
  const Derived& g = derived;
  const double ms = g.m_small, ml = g.m_large, M = g.intruder_mass;
  auto red = [](double a, double b) { return a * b / (a + b); };
  std::vector<PairType> out;
  auto add = [&](const char* name, double meff) {
    out.push_back({name, meff, collisionTime(contact.kn, g.eta_n, meff), restitution(contact.kn, g.eta_n, meff),
                   contactDuration(contact.kn, g.eta_n, meff)});
  };
  if (g.n_small > 0) add("small-small", red(ms, ms));
  if (g.n_small > 0 && g.n_large > 0) add("small-large", red(ms, ml));
  if (g.n_large > 0) add("large-large", red(ml, ml));
  if (g.n_small > 0) add("small-intruder", red(ms, M));
  if (g.n_large > 0) add("large-intruder", red(ml, M));
  if (g.n_small > 0) add("small-wall", ms);
  if (g.n_large > 0) add("large-wall", ml);
  return out;
}

}  // namespace granular_drag
