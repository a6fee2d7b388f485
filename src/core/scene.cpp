// Scene validation and derived quantities.  sceneParams() below is the
// single declaration of the scene's keys and ranges; validate() checks it,
// the io layer parses and lists it, and a unit test checks README.md's
// parameter table against it.
#include "granular_drag/core/scene.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>
#include <stdexcept>

namespace granular_drag {

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string fmt(double v) {
  std::ostringstream o;
  o.precision(10);
  o << v;
  return o.str();
}

}  // namespace

const char* toString(DriveMode m) {
  switch (m) {
    case DriveMode::Force:
      return "force";
    case DriveMode::Velocity:
      return "velocity";
    case DriveMode::Held:
      return "held";
  }
  return "?";
}

namespace {
constexpr DriveMode kDriveModes[] = {DriveMode::Force, DriveMode::Velocity, DriveMode::Held};
}

DriveMode driveModeFromString(const std::string& s) {
  for (DriveMode m : kDriveModes)
    if (s == toString(m)) return m;
  throw SceneError("drive.mode = '" + s + "' is not valid: one of " +
                   rangeText(findSceneParam("drive.mode")->spec));
}

// The scene's keys, in file order.  Ranges: where the four hand-written
// copies of issue 10 disagreed, intruder.mass is (0, 1e9] (what validate
// enforced; the key text said "> 0") and contact.kt is (0, 2 contact.kn]
// (the key text and README; validate also capped it at 1e6, which the
// stability argument, scale-free in kn, does not need).
#define FIELD(member) [](Scene& s) -> void* { return &s.member; }
// phi and drag_force (issue 13, docs/STABILITY.md, "The health guard's
// bounds, measured"): phi = 0.8375 and 0.84 do not pack with the default
// packing settings for every seed, 0.835 does; a 2000 t0 run of the default
// scene stays below the default health.max_overlap = 0.1 d up to |F| = 0.1
// (largest overlap 0.084 d) and passes it at 0.12 (0.104 d).
const std::vector<SceneParam>& sceneParams() {
  using P = ParamType;
  static const std::vector<SceneParam> t = {
      {{"phi", P::Double, "-", openClosed(0.05, 0.835),
        "area fraction of grains + intruder in the free area"},
       FIELD(phi)},
      {{"drag_force", P::Double, "kn d", closed(-0.1, 0.1), "F_drag on the intruder along +x (force mode)"},
       FIELD(drag_force)},
      {{"seed", P::UInt64, "-", anyValue(), "packing seed"}, FIELD(seed)},
      // unstable from 0.14 (docs/STABILITY.md)
      {{"dt_fraction", P::Double, "-", openClosed(0, 0.1),
        "dt as a fraction of the smallest pair time pi/omega"},
       FIELD(dt_fraction)},
      {{"grains.n", P::Int, "-", closed(1, 2e7), "number of mobile grains N"}, FIELD(grains.n)},
      {{"grains.size_ratio", P::Double, "-", closed(1, 3), "large/small diameter"}, FIELD(grains.size_ratio)},
      {{"grains.small_fraction", P::Double, "-", closed(0, 1), "number fraction of small grains"},
       FIELD(grains.small_fraction)},
      {{"intruder.diameter", P::Double, "d", closed(1, 100), "intruder diameter D"},
       FIELD(intruder.diameter)},
      {{"intruder.mass", P::AutoDouble, "m", openClosed(0, 1e9), "intruder mass M; auto: (D/d)^2 m"},
       FIELD(intruder.mass)},
      {{"contact.kn", P::Double, "kn", openClosed(0, 1e6), "normal spring"}, FIELD(contact.kn)},
      // dt is set by kn; a stiffer tangential spring is unstable (docs/STABILITY.md)
      {{"contact.kt", P::Double, "kn", between({1e-6, "contact.kn"}, false, {2, "contact.kn"}, false),
        "tangential spring (below 1e-6 kn the ledger's tangential energy Ft^2/(2 kt) loses its precision)"},
       FIELD(contact.kt)},
      {{"contact.e_n", P::Double, "-", openClosed(0, 1),
        "small-small restitution (eta_n derived from it); checked while contact.eta_n is auto",
        "contact.eta_n"},
       FIELD(contact.e_n)},
      {{"contact.eta_n", P::AutoDouble, "sqrt(m kn)", closed(0, 1e6),
        "normal dashpot; auto: from contact.e_n"},
       FIELD(contact.eta_n)},
      {{"contact.eta_t", P::AutoDouble, "sqrt(m kn)", closed(0, 1e6), "tangential dashpot; auto: eta_n"},
       FIELD(contact.eta_t)},
      {{"contact.mu", P::Double, "-", closed(0, 10), "Coulomb coefficient between particles"},
       FIELD(contact.mu)},
      {{"bottom.mu_b", P::Double, "-", closed(0, 10), "Coulomb coefficient grain-bottom"},
       FIELD(bottom.mu_b)},
      {{"bottom.mass_weighted", P::Bool, "-", oneOf({"true", "false"}),
        "friction mu_b m_i g (true), or mu_b g for every grain as the paper's Eq. 1 is printed (false)"},
       FIELD(bottom.mass_weighted)},
      {{"bottom.g", P::Double, "kn d/m", closed(0, 1), "gravitational acceleration"}, FIELD(bottom.g)},
      {{"bottom.law", P::Enum, "-", oneOf({"static", "regularised", "kinetic"}),
        "how the plate holds a resting grain: exact static friction; mu_b m g v/max(|v|, v_reg); or "
        "nothing (-mu_b m g v/|v|, zero at v = 0) (core/bottom.h)"},
       FIELD(bottom.law)},
      {{"bottom.v_reg", P::Double, "d/t0", openClosed(0, 1),
        "regularisation speed of bottom.law = regularised"},
       FIELD(bottom.v_reg)},
      {{"box.aspect", P::Double, "-", closed(0.1, 20), "Lx/Ly"}, FIELD(box.aspect)},
      {{"box.phi_area", P::Enum, "-", oneOf({"free", "box", "inner"}),
        "the area phi is a fraction of: Lx Ly less the wall disks' halves; Lx Ly; Lx (Ly - d_w)"},
       FIELD(box.phi_area)},
      {{"walls.diameter", P::Double, "d", closed(0.2, 5), "wall particle diameter"}, FIELD(walls.diameter)},
      {{"walls.spacing", P::Double, "d",
        between({0.5, "walls.diameter"}, false, {1, "walls.diameter"}, false),
        "wall particle centre spacing (adjusted to tile Lx)"},
       FIELD(walls.spacing)},
      {{"neighbor.skin", P::Double, "d", openClosed(0, 2), "Verlet skin"}, FIELD(neighbor.skin)},
      {{"compute.threads", P::Int, "-", closed(1, 1024),
        "OpenMP threads of the step; results are bitwise independent of it; a sleeping bed uses them only "
        "while at least 8192 grains a thread are awake (docs/PERFORMANCE.md); more than the cores the "
        "process "
        "may run on is a warning (the extra threads only wait)"},
       FIELD(compute.threads)},
      {{"sleep.enabled", P::Bool, "-", oneOf({"true", "false"}),
        "put resting grains to sleep: skipped until their force exceeds mu_b m g (needs bottom.law = static; "
        "docs/PERFORMANCE.md)"},
       FIELD(sleep.enabled)},
      {{"sleep.velocity", P::Double, "d/t0", closed(0, 1),
        "speed (and a|w|) below which a grain may fall asleep"},
       FIELD(sleep.velocity)},
      {{"sleep.time", P::Double, "t0", closed(0, 1e6),
        "time a grain must stay calm (also |F|, |tau|/a < mu_b m g) before it sleeps"},
       FIELD(sleep.time)},
      {{"sleep.start_asleep", P::Bool, "-", oneOf({"true", "false"}),
        "the packed bed counts as calm for sleep.time already: grains calm on the first step sleep at once"},
       FIELD(sleep.start_asleep)},
      {{"drive.mode", P::Enum, "-",
        oneOf({toString(DriveMode::Force), toString(DriveMode::Velocity), toString(DriveMode::Held)}),
        "how the intruder is driven"},
       FIELD(drive.mode)},
      {{"drive.velocity", P::Double, "d/t0", closed(-10, 10),
        "prescribed v_x in velocity mode (a value other than 0 in another mode is never read: a warning)"},
       FIELD(drive.velocity)},
      {{"drive.schedule", P::String, "t0:kn d", anyValue(),
        "drag force over time, \"t1:F1, t2:F2, ...\": at most 1000 knots, times >= 0 and increasing, each "
        "force in drag_force's range, at most 4096 characters (force mode; empty: the constant drag_force; "
        "core/drive_schedule.h)"},
       FIELD(drive.schedule)},
      {{"drive.schedule_shape", P::Enum, "-", oneOf({"steps", "linear"}),
        "drive.schedule held piecewise constant or interpolated linearly"},
       FIELD(drive.schedule_shape)},
      {{"health.max_overlap", P::Double, "d", openClosed(0, 2),
        "largest overlap before the run stops with an error"},
       FIELD(health.max_overlap)},
      {{"health.max_energy_residual", P::Double, "-", openClosed(0, 10),
        "energy residual / (work + initial energy) before the run stops (ledger on)"},
       FIELD(health.max_energy_residual)},
      {{"health.check_interval", P::Int, "steps", closed(1, 1e9), "steps between energy-balance checks"},
       FIELD(health.check_interval)},
      {{"packing.max_overlap", P::Double, "d", openClosed(0, 0.01),
        "largest overlap accepted after preparation"},
       FIELD(packing.max_overlap)},
      {{"packing.max_iterations", P::Int, "-", closed(100, 1e8), "relaxation budget"},
       FIELD(packing.max_iterations)},
  };
  return t;
}
#undef FIELD

const SceneParam* findSceneParam(const std::string& key) {
  for (const auto& p : sceneParams())
    if (key == p.spec.key) return &p;
  return nullptr;
}

// Linear spring-dashpot, dashpot force eta v_n, effective mass m_eff
// (docs/physics.md, "Linear spring-dashpot facts"):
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
  const double ov = std::exp(-g * tf) * std::sin(w * tf) / w;                            // delta/v0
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
    if (restitution(kn, mid, m_eff) > e)
      lo = mid;
    else
      hi = mid;
  }
  return 0.5 * (lo + hi);
}

void Scene::validate() const {
  Scene& self = const_cast<Scene&>(*this);  // the fields are only read
  auto lookup = [&](const char* key) {
    const SceneParam* p = findSceneParam(key);
    if (!p) throw std::logic_error(std::string("sceneParams: a bound names the unknown key ") + key);
    return paramValue(p->spec.type, p->field(self));
  };
  for (const auto& p : sceneParams()) checkParam(p.spec, paramValue(p.spec.type, p.field(self)), lookup);
  const DriveSchedule sched = driveSchedule();  // throws on bad syntax
  const ParamSpec& fspec = findSceneParam("drag_force")->spec;
  for (const ScheduleKnot& k : sched.knots) {
    try {
      checkParam(fspec, k.force, lookup);
    } catch (const SceneError& e) {
      throw SceneError("drive.schedule: the force at t = " + fmt(k.t) + ": " + e.what());
    }
  }
  if (!sched.empty() && drive.mode != DriveMode::Force)
    throw SceneError(std::string("drive.schedule is set but drive.mode = ") + toString(drive.mode) +
                     ": a force schedule needs drive.mode = force");
  // The packing leaves overlaps up to packing.max_overlap: a health bound at
  // or below it would stop the run at its first check, blaming the contacts.
  if (health.max_overlap <= packing.max_overlap)
    throw SceneError(
        "health.max_overlap = " + fmt(health.max_overlap) +
        " d is not above packing.max_overlap = " + fmt(packing.max_overlap) +
        " d: the packing itself leaves overlaps up to that, so the health check would stop the run "
        "at once; raise health.max_overlap or lower packing.max_overlap");
  // Sleeping freezes a grain whose force stays below its static friction:
  // only the static law has one.
  if (sleep.enabled && bottom.law != BottomLaw::Static)
    throw SceneError(std::string("sleep.enabled = true needs bottom.law = static (it is ") +
                     findSceneParam("bottom.law")->spec.range.choices[static_cast<int>(bottom.law)] +
                     "): only static friction holds a resting grain below a threshold");
}

DriveSchedule Scene::driveSchedule() const {
  return parseDriveSchedule(drive.schedule, drive.schedule_shape == ScheduleShape::Linear, drag_force);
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
  //   phi (Lx Ly - Lx c) = A,  c = pi d_w^2 / (4 s)
  // (box.phi_area = free; box: c = 0; inner: c = d_w).
  const double A = kPi / 4 *
                   (g.n_small * g.d_small * g.d_small + g.n_large * g.d_large * g.d_large +
                    intruder.diameter * intruder.diameter);
  const double dw = walls.diameter;
  // c: the strip of height per unit length that phi's area leaves out
  auto strip = [&](double spacing) {
    switch (box.phi_area) {
      case PhiArea::Free:
        return kPi * dw * dw / (4 * spacing);
      case PhiArea::Box:
        return 0.0;
      case PhiArea::Inner:
        return dw;
    }
    return 0.0;
  };
  double c = strip(walls.spacing);
  double a = box.aspect;
  double Ly = (a * c + std::sqrt(a * a * c * c + 4 * a * A / phi)) / (2 * a);
  double Lx = a * Ly;
  g.n_wall_per_side = std::max(3, static_cast<int>(std::lround(Lx / walls.spacing)));
  g.wall_spacing = Lx / g.n_wall_per_side;
  c = strip(g.wall_spacing);
  Ly = A / (phi * Lx) + c;  // exact phi for this Lx
  g.Lx = Lx;
  g.Ly = Ly;
  // achievedPhi() always divides by the free area (Free's), whatever phi_area
  g.free_area = Lx * Ly - Lx * kPi * dw * dw / (4 * g.wall_spacing);

  // The box must hold the intruder with room around it, and the minimum
  // image must be unique for the largest cut-off.
  const double cut = intruder.diameter / 2 + g.d_large / 2 + neighbor.skin;
  if (Lx < 2 * cut + g.d_large) {
    throw SceneError("box: Lx = " + fmt(Lx) + " d is too small for an intruder of diameter " +
                     fmt(intruder.diameter) + " (needs Lx > " + fmt(2 * cut + g.d_large) +
                     "): raise grains.n or box.aspect");
  }
  if (Ly < intruder.diameter + 2 * g.d_large + dw) {
    throw SceneError("box: Ly = " + fmt(Ly) +
                     " d leaves no room for the intruder between the walls (needs Ly > " +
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
    throw SceneError(
        "dt = " + fmt(g.dt) + " exceeds the dashpot stability limit 0.15 m_eff/max(eta_n, eta_t) = " +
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
    out.push_back({name, meff, collisionTime(contact.kn, g.eta_n, meff),
                   restitution(contact.kn, g.eta_n, meff), contactDuration(contact.kn, g.eta_n, meff)});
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
