// Scheduler: the one run loop of the headless tool and the node.  It steps an
// engine to the next due event in sim time and hands out what fell due as
// plain data (no ROS type; src/ros/ros_conversions turns it into messages).
//
// Streams (sim time, the k-th event of a stream at rate r falls on the first
// step at or after t = k/r, so the mean rate is exact even when 1/(r dt) is
// not a whole number of steps; a rate above one per step gives one event per
// step):
//   intruder sample   every 1/velocity_rate
//   stress snapshot   every 1/max(stress_sample_rate, stress_rate), and one
//                     closing each window (accumulated: grid + sigma_rr)
//   stress window     every 1/stress_rate: the average since the last window
// Extra stops a caller asks for (whole steps; 0 = none):
//   clock_every       at every multiple of this step count (the node's /clock)
//   marker_every      at every multiple of this step count (the node's markers)
//   checkpoint_every  every this many steps counted from the scheduler's start
//   max_steps         an argument of advance(): a step-count limit
//
// What is wanted is an argument of every advance(), never a callback: with
// wants.stress false the stress streams keep their schedule (a window still
// closes on time) but no snapshot is taken and no contact is recorded, so
// nothing is computed that nobody reads.  A window whose snapshots were all
// skipped is not handed out; one partly skipped is handed out with its
// sample count and the length its snapshots cover (each stands for the time
// since the snapshot stop before it), not the window's full length.
//
// Contacts are recorded (Engine::step's record_last) only on a step that ends
// on a wanted stress snapshot or a wanted marker snapshot with contacts.
//
// No allocation per step: the stress buffers are reused; a window is copied
// out once per window.
#pragma once

#include <cstdint>
#include <limits>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/observables.h"

namespace granular_drag {

// The output rates and their defaults (io's RunConfig carries them as
// output.* and takes its defaults from here, so that core does not include
// io and each default is written once).
struct OutputRates {
  double velocity_rate = 2.0;       // intruder samples [1/t0]; 0 off
  double stress_rate = 0.02;        // stress windows [1/t0]; 0 off
  double stress_sample_rate = 1.0;  // snapshots averaged in a window [1/t0]
  double stress_cell = 1.0;         // grid cell [d]
  double kernel_width = 2.0;        // coarse-graining width w [d]
  int surface_bins = 36;            // sigma_rr(theta) bins
  // how the window's grid is accumulated (observables.h): kFast deposits each
  // snapshot on a fine grid and smooths once per window (default); kExact
  // spreads every snapshot's Gaussians (the reference)
  StressMethod stress_method = StressMethod::kFast;
};

struct ExtraStops {
  uint64_t clock_every = 0;       // [steps], absolute multiples; 0 none
  uint64_t marker_every = 0;      // [steps], absolute multiples; 0 none
  uint64_t checkpoint_every = 0;  // [steps] from the scheduler's first step; 0 none
};

// What the caller wants at the next stop (read once per advance()).
struct Wants {
  bool stress = true;            // take stress snapshots and hand out windows
  bool markers = false;          // take a marker snapshot if a marker stop falls due
  bool marker_contacts = false;  // ... and record contacts on its step (pressure colours)
};

struct IntruderSample {
  double time = 0;  // [t0]
  IntruderState state{};
};

struct StressWindow {
  double time = 0;    // end of the window (the stamp) [t0]
  double length = 0;  // sim time the averaged snapshots cover [t0] (the window's span when none was skipped)
  int samples = 0;    // snapshots averaged
  StressField grid;   // averaged grid (divided by `samples`)
  SurfaceStressAccumulator surface;  // summed; sigmaRR() averages
};

// What happened at one stop.
struct StopEvents {
  uint64_t steps = 0;       // steps run by this advance()
  bool intruder = false;    // intruderSample() is new
  bool stress = false;      // stressWindow() is new
  bool clock = false;       // a clock stop
  bool marker_due = false;  // a marker stop (taken or not)
  bool marker = false;      // a marker stop that was wanted: take the snapshot now
  bool checkpoint = false;  // a checkpoint stop
  bool contacts = false;    // Engine::contacts() is from this stop's last step
  bool limit = false;       // max_steps reached
};

class Scheduler {
 public:
  Scheduler(const Engine& e, const OutputRates& rates, const ExtraStops& stops = {});

  // Steps `e` to the next stop (at most max_steps, at least one step when
  // max_steps > 0) and observes what fell due.  A HealthError from the engine
  // propagates; nothing of the failing stop is observed.
  StopEvents advance(Engine& e, const Wants& wants,
                     uint64_t max_steps = std::numeric_limits<uint64_t>::max());

  // Steps from now to the next stop of any stream (>= 1).
  uint64_t stepsToNextStop(const Engine& e) const;

  // Start the streams afresh from the engine's current step (after a reset):
  // the stress window restarts empty.  Clock and marker stops stay on their
  // multiples; the checkpoint count keeps its origin.
  void restart(const Engine& e);

  // Run-time changes (the node's dynamic_reconfigure), from the current step
  // on: the intruder stream at a new rate (its next sample at the next tick
  // of the new rate), the marker stops on multiples of a new step count.
  void setVelocityRate(const Engine& e, double rate);
  void setMarkerEvery(const Engine& e, uint64_t every);

  const IntruderSample& intruderSample() const { return intruder_; }
  const StressWindow& stressWindow() const { return window_; }
  uint64_t stressSnapshots() const { return stress_snapshots_; }
  uint64_t stressWindows() const { return stress_windows_; }
  const OutputRates& rates() const { return rates_; }

 private:
  // A stream at a rate in sim time.
  struct Stream {
    Stream(double rate, double dt);
    void restart(uint64_t step);  // next event strictly after `step`
    void advance(uint64_t step);
    double period, dt;
    uint64_t k = 0, next = std::numeric_limits<uint64_t>::max();
  };
  static uint64_t nextMultiple(uint64_t step, uint64_t every);

  OutputRates rates_;
  ExtraStops stops_;
  double dt_;
  uint64_t origin_;  // first step (checkpoint counting)
  Stream vel_, sample_, msg_;
  uint64_t next_clock_, next_marker_, next_ckpt_;
  uint64_t window_start_;
  uint64_t last_snapshot_step_ = 0;  // the last snapshot stop (taken or skipped), or the window's start
  uint64_t covered_steps_ = 0;       // steps the window's taken snapshots stand for
  StressField field_;
  SurfaceStressAccumulator surface_;
  IntruderSample intruder_;
  StressWindow window_;
  uint64_t stress_snapshots_ = 0, stress_windows_ = 0;
};

}  // namespace granular_drag
