// The engine's life cycle and the step as its list of phases.
//
// Reading one step top to bottom takes five files: this one (the order),
// integrate.cpp (kicks, drift, drive), neighbors.cpp (the list),
// forces.cpp with contact.h and pairs.h (the contact law over the list), and
// sleep.cpp / health.cpp for the optional sleeping and the guard.  With
// compute.threads > 1 and no sleeping, step_team.cpp runs the same phases
// on a team of threads in one parallel region a call.
//
// The integrator is velocity Verlet (kick-drift-kick) with two DEM-specific
// details, explained in integrate.cpp and docs/physics.md ("Time
// integration"): the dashpots see a predicted v(t + dt), and the bottom
// friction is an impulse cap inside each half kick (bottom.h).
#include "granular_drag/core/engine.h"

#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>

#include "granular_drag/core/packing.h"
#include "step_clock.h"

namespace granular_drag {

Engine::Engine(Scene scene) : scene_(std::move(scene)) {
  configureFromScene();
  preparePacking(scene_, scene_.seed, s_);
  // the first list of the packed bed takes as long as several relaxation
  // iterations: the packing's cancel point stays in it (packing.h)
  nl_.setPoll(packingSetupPoll(scene_));
  rebuildAfterEdit();
  nl_.setPoll({});
}

Engine::Engine(Scene scene, State state, FromState) : scene_(std::move(scene)), s_(std::move(state)) {
  configureFromScene();
}

void Engine::configureFromScene() {
  scene_.derive();
  dt_ = scene_.derived.dt;
  cp_ = {scene_.contact.kn, scene_.contact.kt, scene_.derived.eta_n, scene_.derived.eta_t, scene_.contact.mu};
  friction_on_ = scene_.contact.mu > 0;
  mode_ = scene_.drive.mode;
  drag_force_ = scene_.drag_force;
  schedule_ = scene_.driveSchedule();
  schedule_on_ = !schedule_.empty();
  if (schedule_on_) drag_force_ = schedule_.forceAt(s_.time);
  drive_velocity_ = scene_.drive.velocity;
  sleep_on_ = scene_.sleep.enabled;
  nl_.setIncremental(sleep_on_);  // sleepers stay put: rebuild around the movers (neighbors.h)
  nl_.setTrackCarry(sleep_on_);   // and their pairs' stored forces follow the list (forces.cpp)
  configureThreads();
}

void Engine::configureThreads() {
#ifdef _OPENMP
  nt_ = scene_.compute.threads;
#else
  nt_ = 1;  // built without OpenMP: the serial loops (same results)
#endif
  buffered_ = nt_ > 1 || sleep_on_;
  slabs_ = nt_ > 1 && !sleep_on_;
  nt_run_ = nt_;
  nl_.setThreads(nt_);
}

// A resumed run on another machine (io/checkpoint.h): the thread count is
// not physics, the results are the same bits.  A sleeping bed stays
// buffered whatever the count, so its stored pair forces (which carry the
// sleepers' forces) are kept; without sleep every step fills the buffers
// afresh, so a change of kernel only has to rebuild them, and the slabs.
void Engine::setThreads(int threads) {
  scene_.compute.threads = threads;
  const bool was_buffered = buffered_;
  configureThreads();
  if (buffered_ != was_buffered) pairs_for_rebuild_ = -1;
  slabs_for_rebuild_ = -1;
}

void Engine::reset(uint64_t seed) {
  State fresh;  // as the constructor packs: into a new State, here beside the running one
  preparePacking(scene_, seed, fresh);
  fresh.time = s_.time;  // ROS time stays monotonic across a reset
  fresh.step = s_.step;
  s_ = std::move(fresh);
  s_.intruder_angle = 0;  // a new packing: the intruder starts unturned
  ledger_ = EnergyLedger{};
  max_overlap_seen_ = 0;
  failure_.reset();
  rebuildAfterEdit();
}

void Engine::rebuildAfterEdit() {
  const double dmax = std::max({scene_.derived.d_small, scene_.derived.d_large, scene_.walls.diameter});
  nl_.configure(scene_.neighbor.skin, dmax, s_);
  nl_.update(s_, true);
  initSleep();
  for (int i = 0; i < s_.size(); ++i) {
    s_.vpx[i] = s_.vx[i];
    s_.vpy[i] = s_.vy[i];
    s_.wp[i] = s_.w[i];
  }
  applyDriveConstraint();
  computeForces(false);
  ledger_.initial = kineticEnergy() + elasticEnergy();
}

void Engine::setExternalForce(int i, double fx, double fy) {
  for (auto& x : external_)
    if (x.i == i) {
      x.fx = fx;
      x.fy = fy;
      return;
    }
  external_.push_back({i, fx, fy});
}

void Engine::command(DriveMode mode, double value) {
  schedule_on_ = false;
  if (mode == DriveMode::Force) drag_force_ = value;
  if (mode == DriveMode::Velocity) drive_velocity_ = value;
  if (mode == mode_ && mode != DriveMode::Velocity) return;  // nothing imposed changes
  // A switch that changes the intruder's velocity is work done by the drive.
  const double ke0 = 0.5 * s_.mass[0] * (s_.vx[0] * s_.vx[0] + s_.vy[0] * s_.vy[0]) +
                     0.5 * s_.w[0] * s_.w[0] / s_.inv_inertia[0];
  mode_ = mode;
  applyDriveConstraint();
  const double ke1 = 0.5 * s_.mass[0] * (s_.vx[0] * s_.vx[0] + s_.vy[0] * s_.vy[0]) +
                     0.5 * s_.w[0] * s_.w[0] / s_.inv_inertia[0];
  ledger_.work_in += ke1 - ke0;
}

void Engine::enableLedger(bool on) {
  if (on && !ledger_on_) {
    ledger_ = EnergyLedger{};
    ledger_.initial = kineticEnergy() + elasticEnergy();
  }
  ledger_on_ = on;
}

// ---------------------------------------------------------------- the step

void Engine::step(int n, bool record_last) {
  if (failure_) throw *failure_;
#ifdef _OPENMP
  if (slabs_ && !omp_in_parallel()) {
    stepTeam(n, record_last);  // step_team.cpp: the same phases on a team of threads
    return;
  }
#endif
  for (int k = 0; k < n; ++k) stepOne(record_last && k == n - 1);
}

// A sleeping bed on several threads: a step with fewer than
// kAwakePerThread (engine.h) awake grains a thread runs its regions on one thread
// (the results do not depend on the thread count).  The buffered kernel's
// regions cost more than they share out there: at N = 2e5 with 99 % asleep
// (~1200 awake) two threads ran at 0.54x one thread (OMP_WAIT_POLICY=passive;
// 0.62x with the default policy), at N = 2e4 with ~3500 awake at 0.76x
// (0.97x), and only a bed awake throughout gained (1.16x at 2e4, 1.26x at
// 2e5; docs/PERFORMANCE.md, "Sleeping grains").
void Engine::stepOne(bool record) {
  if (sleep_on_ && nt_ > 1) {
    const int awake = static_cast<int>(awakeGrains().size());
    nt_run_ = awake >= kAwakePerThread * nt_ ? nt_ : 1;
    nl_.setThreads(nt_run_);
  }
  const StepClock::time_point t0 = StepClock::now();
  kickDrift();  // integrate.cpp
  const StepClock::time_point t1 = StepClock::now();
  // with sleeping, only the awake grains can have moved (sleep.cpp)
  if (sleep_on_ ? nl_.update(s_, awakeGrains()) : nl_.update(s_)) ++profile_.rebuilds;  // neighbors.cpp
  profile_.kick_drift += seconds(t0, t1);
  profile_.neighbors += seconds(t1, StepClock::now());
  stepFromForces(record);
}

void Engine::stepFromForces(bool record) {
  // drive.schedule at the force time t + dt (drive_schedule.h); the drift
  // above booked its work with the force of the last force phase
  scheduleForce();
  const StepClock::time_point t2 = StepClock::now();
  computeForces(record);      // forces.cpp
  if (sleep_on_) wakePass();  // sleep.cpp
  const StepClock::time_point t3 = StepClock::now();
  secondKick();                // integrate.cpp
  if (sleep_on_) sleepPass();  // sleep.cpp
  profile_.forces += seconds(t2, t3);
  profile_.kick += seconds(t3, StepClock::now());
  endStep();
}

void Engine::scheduleForce() {
  if (schedule_on_) drag_force_ = schedule_.forceAt(s_.time + dt_);
}

void Engine::endStep() {
  s_.time += dt_;
  s_.intruder_angle += dt_ * s_.w[0];  // intruder/pose orientation only
  ++s_.step;
  ++profile_.steps;
  if (ledger_on_ && s_.step % static_cast<uint64_t>(scene_.health.check_interval) == 0)
    checkEnergy();  // health.cpp
}

IntruderState Engine::intruder() const {
  return {s_.intruderXUnwrapped(), s_.y[0],       s_.vx[0],      s_.vy[0],         s_.w[0],
          intruder_cfx_,           intruder_cfy_, intruder_ctq_, s_.intruder_angle};
}

}  // namespace granular_drag
