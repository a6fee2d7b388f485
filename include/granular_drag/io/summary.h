// Run summaries (JSON) and steady-state statistics of a time series.
// No ROS include.
#pragma once

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "granular_drag/core/drive_schedule.h"

namespace granular_drag {

// Steady-state mean of a series v sampled at increasing times t, and its
// standard error.  One definition, implemented here and in
// scripts/analysis/drag_law.py (steady_speed), which agree to rounding on
// the same series (tests/unit/test_steady_state.cpp and
// tests/python/test_steady_state.py read the same cases); stated in
// docs/VALIDATION_METHODS.md, "Steady speed V of one run":
//
//  1. Truncation i0.  transient >= 0: the first sample with t >= transient
//     (none: the last sample alone).  transient < 0: MSER-5 (White 1997):
//     batch means b_k of samples 5k..5k+4 (k < nb = floor(n/5); the tail of
//     n mod 5 samples takes no part); with nb < 4, i0 = 0; otherwise the d
//     in 0..floor(nb/2) that minimises
//       sum_{k>=d} (b_k - mean_{k>=d} b)^2 / (nb - d)^2
//     (the smallest such d on a tie), and i0 = 5 d; the sums of every
//     tail in one pass from the end (Welford's update), O(n).
//  2. transient = t[i0], samples m = n - i0.
//  3. mean = the mean of all m samples v[i0..n).
//  4. stderr: B = min(20, m) batches of L = floor(m/B) consecutive samples
//     from i0 (the last m - B L samples take no part); with batch means c_j
//     and their mean cbar (the mean over whole batches),
//       stderr = sqrt( sum_j (c_j - cbar)^2 / (B - 1) / B );
//     NaN when m < 2.  An empty series gives NaN everywhere.
// Every sum runs left to right, so that both languages round alike.
struct SteadyStats {
  double mean = 0, stderr_ = 0, transient = 0;  // NaN where undefined (see above)
  size_t samples = 0;
};
SteadyStats steadyState(const std::vector<double>& t, const std::vector<double>& v, double transient);

// The intruder's displacement over the second half of the samples' time
// span divided by that time (x unwrapped): a speed with no transient cut to
// choose (the summary's last_half_speed; docs/VALIDATION_METHODS.md).  From
// the first sample at or after the span's midpoint to the last; NaN with
// fewer than two samples.
double lastHalfSpeed(const std::vector<double>& t, const std::vector<double>& x);

// One segment of a drive.schedule run, from the intruder's samples (t, x
// unwrapped, v_x): the yield protocols of docs/VALIDATION_METHODS.md
// ("Yield force: three protocols") read these.  A segment runs from a knot
// (or t = 0 before the first knot) to the next knot or the run's end.
struct ScheduleSegment {
  double t_start = 0, t_end = 0;          // [t0]
  double force_start = 0, force_end = 0;  // the schedule's F at both ends [kn d]
  double x_start = 0, x_end = 0;          // intruder x at the segment's first and last sample [d]
  double late_speed = 0;                  // mean v_x over the segment's second half (NaN: no sample)
  double t_move = 0, force_move = 0;      // first sample with x - x_start >= move_distance (NaN: none)
  size_t samples = 0;
};
std::vector<ScheduleSegment> scheduleSegments(const DriveSchedule& s, double t_end,
                                              const std::vector<double>& t, const std::vector<double>& x,
                                              const std::vector<double>& v, double move_distance);
std::string scheduleSegmentsJson(const std::vector<ScheduleSegment>& segs);

// A flat JSON object of numbers, booleans and strings, in insertion order.
class JsonObject {
 public:
  void num(const std::string& k, double v);
  void boolean(const std::string& k, bool v);
  void str(const std::string& k, const std::string& v);
  void raw(const std::string& k, const std::string& json);  // nested JSON text
  std::string text() const;
  // Write to path.tmp then rename (finishTempFile): a reader never sees half a
  // file; FileError on failure.
  void writeAtomically(const std::string& path) const;

 private:
  std::vector<std::pair<std::string, std::string>> items_;
};

std::string jsonEscape(const std::string& s);

}  // namespace granular_drag
