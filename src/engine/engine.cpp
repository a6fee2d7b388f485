// The time step.  Velocity Verlet (kick-drift-kick), with two DEM-specific
// details:
//
// 1. Velocity-dependent forces (the dashpots) need v at the force time
//    t + dt, which Verlet does not have yet.  LAMMPS uses v(t + dt/2), an
//    O(dt) lag.  Here the dashpots use the prediction
//        v_pred(t + dt) = 2 v(t + dt/2) - v(t)  ( = v(t) + dt a(t) )
//    which is O(dt^2) accurate and costs one fused multiply-add per particle.
// 2. Bottom friction acts inside each half kick as an impulse cap
//    (bottom.h): no chatter, exact stop, exact static friction.
//
// Energy ledger (when enabled): work by the drive and every dissipation
// channel are accumulated per step from the same quantities the integrator
// uses, so the balance residual measures the integration error alone.
#include "granular_drag/engine.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>

#include "granular_drag/bottom.h"
#include "granular_drag/packing.h"

namespace granular_drag {

namespace {
using Clock = std::chrono::steady_clock;
inline double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}
}  // namespace

double EnergyLedger::residual() const {
  return (kinetic + elastic - initial) - work_in +
         (dissipated_normal + dissipated_tangential + dissipated_sliding + dissipated_bottom);
}

double EnergyLedger::relativeResidual() const {
  double scale = std::max({std::fabs(work_in),
                           dissipated_normal + dissipated_tangential + dissipated_sliding + dissipated_bottom,
                           initial, 1e-300});
  return residual() / scale;
}

Engine::Engine(Scene scene) : scene_(std::move(scene)) {
  configureFromScene();
  preparePacking(scene_, scene_.seed, s_);
  rebuildAfterEdit();
}

Engine::Engine(Scene scene, State state, FromState) : scene_(std::move(scene)), s_(std::move(state)) {
  configureFromScene();
}

void Engine::configureFromScene() {
  scene_.derive();
  dt_ = scene_.derived.dt;
  cp_ = {scene_.contact.kn, scene_.contact.kt, scene_.derived.eta_n, scene_.derived.eta_t,
         scene_.contact.mu};
  friction_on_ = scene_.contact.mu > 0;
  mode_ = scene_.drive.mode;
  drag_force_ = scene_.drag_force;
  drive_velocity_ = scene_.drive.velocity;
}

void Engine::reset(uint64_t seed) {
  const double t = s_.time;
  const uint64_t st = s_.step;
  preparePacking(scene_, seed, s_);
  s_.time = t;  // ROS time stays monotonic across a reset
  s_.step = st;
  ledger_ = EnergyLedger{};
  max_overlap_seen_ = 0;
  failure_.reset();
  rebuildAfterEdit();
}

void Engine::rebuildAfterEdit() {
  const double dmax = std::max({scene_.derived.d_small, scene_.derived.d_large, scene_.walls.diameter});
  nl_.configure(scene_.neighbor.skin, dmax, s_);
  nl_.update(s_, true);
  for (int i = 0; i < s_.size(); ++i) {
    s_.vpx[i] = s_.vx[i];
    s_.vpy[i] = s_.vy[i];
    s_.wp[i] = s_.w[i];
  }
  applyDriveConstraint();
  dispatchForces(false);
  ledger_.initial = kineticEnergy() + elasticEnergy();
}

void Engine::setDragForce(double f) { drag_force_ = f; }

void Engine::setExternalForce(int i, double fx, double fy) {
  for (auto& x : external_)
    if (x.i == i) {
      x.fx = fx;
      x.fy = fy;
      return;
    }
  external_.push_back({i, fx, fy});
}

void Engine::setDrive(DriveMode mode, double velocity) {
  // A switch that changes the intruder's velocity is work done by the drive.
  const double ke0 = 0.5 * s_.mass[0] * (s_.vx[0] * s_.vx[0] + s_.vy[0] * s_.vy[0]) +
                     0.5 * s_.w[0] * s_.w[0] / s_.inv_inertia[0];
  mode_ = mode;
  drive_velocity_ = velocity;
  applyDriveConstraint();
  const double ke1 = 0.5 * s_.mass[0] * (s_.vx[0] * s_.vx[0] + s_.vy[0] * s_.vy[0]) +
                     0.5 * s_.w[0] * s_.w[0] / s_.inv_inertia[0];
  ledger_.work_in += ke1 - ke0;
}

void Engine::applyDriveConstraint() {
  if (mode_ == DriveMode::Force) return;
  const double v = mode_ == DriveMode::Velocity ? drive_velocity_ : 0.0;
  s_.vx[0] = s_.vpx[0] = v;
  s_.vy[0] = s_.vpy[0] = 0.0;
  s_.w[0] = s_.wp[0] = 0.0;
}

void Engine::enableLedger(bool on) {
  if (on && !ledger_on_) {
    ledger_ = EnergyLedger{};
    ledger_.initial = kineticEnergy() + elasticEnergy();
  }
  ledger_on_ = on;
}

// ---------------------------------------------------------------- kicks

// Half kick of the mobile grains with bottom friction; the intruder per mode.
void Engine::kick() {
  State& s = s_;
  const double h = 0.5 * dt_;
  const double J = scene_.bottom.mu_b * scene_.bottom.g * h;
  const int n1 = s.mobileEnd();
  double diss = 0;
  if (mode_ == DriveMode::Force) {
    s.vx[0] += h * s.fx[0] * s.inv_mass[0];
    s.vy[0] += h * s.fy[0] * s.inv_mass[0];
    s.w[0] += h * s.tq[0] * s.inv_inertia[0];
  } else {
    applyDriveConstraint();
  }
  // NaN and inf propagate through a sum: one add per particle checks all.
  double checksum = s.vx[0] + s.vy[0] + s.w[0];
  for (int i = 1; i < n1; ++i) {
    double vx = s.vx[i] + h * s.fx[i] * s.inv_mass[i];
    double vy = s.vy[i] + h * s.fy[i] * s.inv_mass[i];
    diss += bottomFrictionKick(vx, vy, J, s.mass[i]);
    s.vx[i] = vx;
    s.vy[i] = vy;
    s.w[i] += h * s.tq[i] * s.inv_inertia[i];
    checksum += vx + vy + s.w[i];
  }
  if (ledger_on_) ledger_.dissipated_bottom += diss;
  if (!std::isfinite(checksum)) checkFinite(checksum);
}

// ---------------------------------------------------------------- forces

template <bool Friction, bool Ledger, bool Record>
void Engine::computeForces() {
  State& s = s_;
  const int n = s.size();
  const double Lx = s.Lx;
  const ContactParams c = cp_;
  const double dt = dt_;
  double* __restrict fx = s.fx.data();
  double* __restrict fy = s.fy.data();
  double* __restrict tq = s.tq.data();
  const double* __restrict x = s.x.data();
  const double* __restrict y = s.y.data();
  const double* __restrict vx = s.vpx.data();
  const double* __restrict vy = s.vpy.data();
  const double* __restrict w = s.wp.data();
  const double* __restrict rad = s.radius.data();
  const int32_t* __restrict start = nl_.start.data();
  const int32_t* __restrict nbr = nl_.nbr.data();
  double* __restrict hist = nl_.history.data();
  std::memset(fx, 0, sizeof(double) * n);
  std::memset(fy, 0, sizeof(double) * n);
  std::memset(tq, 0, sizeof(double) * n);
  if constexpr (Record) contacts_.clear();
  double max_ov = 0, d_n = 0, d_t = 0, d_s = 0;

  for (int i = 0; i < n; ++i) {
    const double xi = x[i], yi = y[i], ai = rad[i];
    const double vxi = vx[i], vyi = vy[i], wi = w[i];
    double fxi = 0, fyi = 0, tqi = 0;
    for (int k = start[i], ke = start[i + 1]; k < ke; ++k) {
      const int j = nbr[k];
      double dx = wrapDx(xi - x[j], Lx);
      const double dy = yi - y[j];
      const double aj = rad[j];
      const double cut = ai + aj;
      const double r2 = dx * dx + dy * dy;
      if (r2 >= cut * cut) {
        if constexpr (Friction) {
          if constexpr (Ledger) d_s += 0.5 * c.kt * hist[k] * hist[k];  // spring lost on separation
          hist[k] = 0.0;
        }
        continue;
      }
      const double r = std::sqrt(r2);
      const double inv_r = 1.0 / r;
      const double nx = dx * inv_r, ny = dy * inv_r;
      const double delta = cut - r;
      max_ov = std::max(max_ov, delta);
      const double dvx = vxi - vx[j], dvy = vyi - vy[j];
      const double v_n = dvx * nx + dvy * ny;
      // t = (-ny, nx); slip of i's contact point relative to j's
      const double v_t = -dvx * ny + dvy * nx - (ai * wi + aj * w[j]);
      const double xi_old = Friction ? hist[k] : 0.0;
      const PairForce pf = contactForce<Friction>(c, delta, v_n, v_t, xi_old, dt);
      const double Fx = pf.fn * nx - pf.ft * ny;
      const double Fy = pf.fn * ny + pf.ft * nx;
      fxi += Fx;
      fyi += Fy;
      fx[j] -= Fx;
      fy[j] -= Fy;
      if constexpr (Friction) {
        hist[k] = pf.xi;
        tqi -= ai * pf.ft;
        tq[j] -= aj * pf.ft;
      }
      if constexpr (Ledger) {
        d_n += pf.p_n * dt;
        if constexpr (Friction) {
          // tangential energy lost this step: work taken from the motion
          // minus what the spring stored
          const double lost = -pf.ft * v_t * dt - 0.5 * c.kt * (pf.xi * pf.xi - xi_old * xi_old);
          if (pf.sliding) d_s += lost;
          else d_t += lost;
        }
      }
      if constexpr (Record) {
        double cx = xi - ai * nx;
        if (cx >= 0.5 * Lx) cx -= Lx;
        if (cx < -0.5 * Lx) cx += Lx;
        contacts_.push_back({i, j, Fx, Fy, dx, dy, cx, yi - ai * ny});
      }
    }
    fx[i] += fxi;
    fy[i] += fyi;
    tq[i] += tqi;
  }

  max_overlap_seen_ = std::max(max_overlap_seen_, max_ov);
  if (max_ov > scene_.health.max_overlap) checkOverlap(max_ov);
  intruder_cfx_ = fx[0];
  intruder_cfy_ = fy[0];
  intruder_ctq_ = tq[0];
  if (mode_ == DriveMode::Force) fx[0] += drag_force_;
  for (const External& ex : external_) {
    fx[ex.i] += ex.fx;
    fy[ex.i] += ex.fy;
  }
  if constexpr (Ledger) {
    ledger_.dissipated_normal += d_n;
    ledger_.dissipated_tangential += d_t;
    ledger_.dissipated_sliding += d_s;
  }
}

void Engine::dispatchForces(bool record) {
  const bool f = friction_on_, l = ledger_on_;
  if (record) {
    if (f && l) computeForces<true, true, true>();
    else if (f) computeForces<true, false, true>();
    else if (l) computeForces<false, true, true>();
    else computeForces<false, false, true>();
  } else {
    if (f && l) computeForces<true, true, false>();
    else if (f) computeForces<true, false, false>();
    else if (l) computeForces<false, true, false>();
    else computeForces<false, false, false>();
  }
}

// ---------------------------------------------------------------- step

// ---------------------------------------------------------------- health

void Engine::fail(const std::string& what, std::vector<int> particles) {
  char when[96];
  std::snprintf(when, sizeof when, " (step %llu, t = %.6g t0)", static_cast<unsigned long long>(s_.step), s_.time);
  failure_ = std::make_shared<HealthError>(what + when, s_.step, s_.time, std::move(particles));
  throw *failure_;
}

void Engine::checkFinite(double) {
  std::vector<int> bad;
  std::string first;
  for (int i = 0; i < s_.mobileEnd(); ++i) {
    if (std::isfinite(s_.vx[i]) && std::isfinite(s_.vy[i]) && std::isfinite(s_.w[i]) && std::isfinite(s_.x[i]) &&
        std::isfinite(s_.y[i]))
      continue;
    if (bad.size() < 16) bad.push_back(i);
  }
  std::string list;
  for (int i : bad) list += (list.empty() ? "" : ", ") + std::to_string(i);
  fail("health: non-finite velocity or position of particle(s) " + list +
           " (0 is the intruder): the integration blew up; lower dt_fraction or the drive",
       bad);
}

void Engine::checkOverlap(double max_ov) {
  // Find the pair (rare path: only when the bound is crossed).
  int bi = -1, bj = -1;
  const State& s = s_;
  for (int i = 0; i < s.size() && bi < 0; ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      const int j = nl_.nbr[k];
      double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
      double cut = s.radius[i] + s.radius[j];
      if (cut - std::sqrt(dx * dx + dy * dy) >= max_ov) {
        bi = i;
        bj = j;
        break;
      }
    }
  }
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "health: overlap %.4g d between particles %d and %d exceeds health.max_overlap = %.4g d "
                "(0 is the intruder; indices above N are walls): contacts are too soft for this drive or dt is too large",
                max_ov, bi, bj, scene_.health.max_overlap);
  fail(buf, {bi, bj});
}

void Engine::checkEnergy() {
  const EnergyLedger L = energy();
  const double scale = std::max(std::fabs(L.work_in), 1e-12);
  if (std::fabs(L.residual()) / scale > scene_.health.max_energy_residual && std::fabs(L.residual()) > 1e-9) {
    char buf[256];
    std::snprintf(buf, sizeof buf,
                  "health: energy residual %.4g kn d^2 is %.3g of the work done (bound health.max_energy_residual = %.3g): "
                  "the integration is inaccurate; lower dt_fraction",
                  L.residual(), std::fabs(L.residual()) / scale, scene_.health.max_energy_residual);
    fail(buf, {});
  }
}

void Engine::step(int n, bool record_last) {
  if (failure_) throw *failure_;
  State& s = s_;
  const int n1 = s.mobileEnd();
  const double dt = dt_;
  const double halfLx = 0.5 * s.Lx;
  for (int k = 0; k < n; ++k) {
    auto t0 = Clock::now();
    // Phase 1: half kick, drift, predict.
    // remember v(t) for the prediction
    for (int i = 0; i < n1; ++i) {
      s.vpx[i] = s.vx[i];
      s.vpy[i] = s.vy[i];
      s.wp[i] = s.w[i];
    }
    kick();
    for (int i = 0; i < n1; ++i) {
      s.vpx[i] = 2.0 * s.vx[i] - s.vpx[i];
      s.vpy[i] = 2.0 * s.vy[i] - s.vpy[i];
      s.wp[i] = 2.0 * s.w[i] - s.wp[i];
      double xn = s.x[i] + dt * s.vx[i];
      if (xn >= halfLx) {
        xn -= s.Lx;
        if (i == 0) ++s.intruder_image;
      } else if (xn < -halfLx) {
        xn += s.Lx;
        if (i == 0) --s.intruder_image;
      }
      s.x[i] = xn;
      s.y[i] += dt * s.vy[i];
    }
    if (mode_ != DriveMode::Force) applyDriveConstraint();
    if (ledger_on_) {
      // Work by the drive over this step.  Force mode: F_drag times the
      // drift, exact for Verlet.  Velocity mode: minus the contact force's
      // work on the held intruder (the controller's power).
      if (mode_ == DriveMode::Force) ledger_.work_in += drag_force_ * dt * s.vx[0];
      else if (mode_ == DriveMode::Velocity) ledger_.work_in -= intruder_cfx_ * dt * s.vx[0] * 0.5;
      for (const External& ex : external_) ledger_.work_in += dt * (ex.fx * s.vx[ex.i] + ex.fy * s.vy[ex.i]);
    }
    auto t1 = Clock::now();
    profile_.kick_drift += std::chrono::duration<double>(t1 - t0).count();

    // Phase 2: neighbour list.
    if (nl_.update(s)) ++profile_.rebuilds;
    auto t2 = Clock::now();
    profile_.neighbors += std::chrono::duration<double>(t2 - t1).count();

    // Phase 3: forces.
    dispatchForces(record_last && k == n - 1);
    auto t3 = Clock::now();
    profile_.forces += std::chrono::duration<double>(t3 - t2).count();

    // Phase 4: second half kick.
    if (ledger_on_ && mode_ == DriveMode::Velocity) ledger_.work_in -= intruder_cfx_ * dt * s.vx[0] * 0.5;
    kick();
    profile_.kick += since(t3);
    s.time += dt;
    ++s.step;
    ++profile_.steps;
    if (ledger_on_ && s.step % static_cast<uint64_t>(scene_.health.check_interval) == 0) checkEnergy();
  }
}

// ---------------------------------------------------------------- observables

IntruderState Engine::intruder() const {
  return {s_.intruderXUnwrapped(), s_.y[0], s_.vx[0], s_.vy[0], s_.w[0],
          intruder_cfx_, intruder_cfy_, intruder_ctq_};
}

double Engine::kineticEnergy() const {
  double e = 0;
  for (int i = 0; i < s_.mobileEnd(); ++i) {
    e += 0.5 * s_.mass[i] * (s_.vx[i] * s_.vx[i] + s_.vy[i] * s_.vy[i]);
    if (s_.inv_inertia[i] > 0) e += 0.5 * s_.w[i] * s_.w[i] / s_.inv_inertia[i];
  }
  return e;
}

double Engine::elasticEnergy() const {
  double e = 0;
  const State& s = s_;
  for (int i = 0; i < s.size(); ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      int j = nl_.nbr[k];
      double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
      double cut = s.radius[i] + s.radius[j];
      double r2 = dx * dx + dy * dy;
      if (r2 >= cut * cut) continue;
      double delta = cut - std::sqrt(r2);
      e += 0.5 * cp_.kn * delta * delta;
      if (friction_on_) e += 0.5 * cp_.kt * nl_.history[k] * nl_.history[k];
    }
  }
  return e;
}

EnergyLedger Engine::energy() const {
  EnergyLedger l = ledger_;
  l.kinetic = kineticEnergy();
  l.elastic = elasticEnergy();
  return l;
}

double Engine::currentMaxOverlap() const {
  double m = 0;
  const State& s = s_;
  for (int i = 0; i < s.size(); ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      int j = nl_.nbr[k];
      double dx = wrapDx(s.x[i] - s.x[j], s.Lx), dy = s.y[i] - s.y[j];
      double cut = s.radius[i] + s.radius[j];
      double r2 = dx * dx + dy * dy;
      if (r2 < cut * cut) m = std::max(m, cut - std::sqrt(r2));
    }
  }
  return m;
}

double Engine::achievedPhi() const {
  double a = 0;
  for (int i = 0; i < s_.mobileEnd(); ++i) a += M_PI * s_.radius[i] * s_.radius[i];
  return a / scene_.derived.free_area;
}

uint64_t Engine::stateHash() const {
  uint64_t h = 1469598103934665603ull;
  auto mix = [&](const void* p, size_t bytes) {
    const unsigned char* c = static_cast<const unsigned char*>(p);
    for (size_t b = 0; b < bytes; ++b) {
      h ^= c[b];
      h *= 1099511628211ull;
    }
  };
  for (const auto* v : {&s_.x, &s_.y, &s_.vx, &s_.vy, &s_.w})
    mix(v->data(), v->size() * sizeof(double));
  // the tangential history of the pairs in contact, with their indices: the
  // list's other (zero) entries depend on when it was last rebuilt, which
  // does not change the dynamics (a restarted run rebuilds at another step)
  for (int i = 0; i < s_.size(); ++i) {
    for (int k = nl_.start[i]; k < nl_.start[i + 1]; ++k) {
      if (nl_.history[k] == 0.0) continue;
      const int32_t ij[2] = {i, nl_.nbr[k]};
      mix(ij, sizeof ij);
      mix(&nl_.history[k], sizeof(double));
    }
  }
  mix(&s_.time, sizeof(s_.time));
  mix(&s_.intruder_image, sizeof(s_.intruder_image));
  return h;
}

}  // namespace granular_drag
