// A drag force that changes during a run (scene key drive.schedule): the
// from-rest, step-down (stopping) and quasi-static-ramp protocols of the
// yield force are all one run of the headless tool (docs/VALIDATION_METHODS.md,
// "Yield force: three protocols").
//
// Text form, times in t0 of simulated time since the packing (a resumed run
// continues the same clock), forces in kn d:
//     "t_1:F_1, t_2:F_2, ..."      t_1 < t_2 < ... , t_1 >= 0
// Before t_1 the force is the scene's drag_force.  With drive.schedule_shape
//   steps   F = F_k on [t_k, t_k+1) and F_last after the last knot;
//   linear  F goes linearly from F_k at t_k to F_k+1 at t_k+1, and from
//           drag_force at t = 0 to F_1 at t_1 when t_1 > 0; F_last after.
// The engine evaluates it once per step at the force time (engine.cpp); a
// drive command (the node's rig) replaces it for the rest of the run.
#pragma once

#include <string>
#include <vector>

namespace granular_drag {

struct ScheduleKnot {
  double t = 0, force = 0;
};

struct DriveSchedule {
  std::vector<ScheduleKnot> knots;  // empty: the constant drag_force
  bool linear = false;
  double initial = 0;  // drag_force, before the first knot

  bool empty() const { return knots.empty(); }
  double forceAt(double t) const;
  // Index of the segment holding t: -1 before the first knot, k on [t_k, t_k+1).
  int segmentAt(double t) const;
};

constexpr int kMaxScheduleKnots = 1000;

// Parses the text form; throws SceneError naming drive.schedule and what is
// wrong (syntax, order, more than kMaxScheduleKnots knots).  The forces'
// range is checked by Scene::validate against drag_force's.
DriveSchedule parseDriveSchedule(const std::string& text, bool linear, double initial);

}  // namespace granular_drag
