// Observer: samples a running engine on a schedule in sim time and hands
// finished messages to a sink (a bag, or ROS publishers).  Shared by the
// headless tool and the node, so both publish the same topics at the same
// configured rates from the same code.
//
//   intruder topics   every 1/velocity_rate
//   stress snapshots  every 1/stress_sample_rate (accumulated: grid + sigma_rr)
//   stress messages   every 1/stress_rate: the average since the last message
//
// The caller asks `stepsUntilNext()` how far to run, steps with
// record_last = wantsContacts(), then calls `observe()`.  Work a sink does not
// want (sink.wantStress() false: nobody subscribed) is never done.
#pragma once

#include <functional>

#include "granular_drag/core/engine.h"
#include "granular_drag/ros/ros_conversions.h"
#include "granular_drag/io/scene_file.h"
#include "granular_drag/core/observables.h"

namespace granular_drag {

class ObservationSink {
 public:
  virtual ~ObservationSink() = default;
  virtual void intruder(const geometry_msgs::TwistStamped& v, const geometry_msgs::PoseStamped& p,
                        const geometry_msgs::WrenchStamped& w) = 0;
  virtual void stress(const StressGrid& g, const SurfaceStress& s) = 0;
  virtual bool wantStress() const { return true; }
};

class Observer {
 public:
  Observer(const Engine& e, const RunConfig& rc);
  // Steps to run before the next observation (>= 1).
  int stepsUntilNext(const Engine& e) const;
  // True if the step about to finish at the next observation needs contacts.
  bool wantsContacts(const Engine& e, const ObservationSink& sink) const;
  // Call after stepping; emits what is due.
  void observe(const Engine& e, ObservationSink& sink);
  // Start the schedule afresh from the engine's current time (after a reset).
  void restart(const Engine& e);
  uint64_t stressSnapshots() const { return stress_snapshots_; }

 private:
  struct Clock {
    Clock(double rate, double dt);
    void restart(uint64_t step);  // next event strictly after `step`
    void advance(uint64_t step);
    double period, dt;
    uint64_t k = 0, next = 0;  // events so far, step of the next one
  };
  RunConfig rc_;
  double dt_;
  Clock vel_, sample_, msg_;
  uint64_t window_start_;
  StressField field_;
  SurfaceStressAccumulator surface_;
  uint64_t stress_snapshots_ = 0;
};

}  // namespace granular_drag
