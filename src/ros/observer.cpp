#include "granular_drag/ros/observer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_drag {

// Schedules are in sim time: the k-th event of a stream at rate r falls on
// the first step at or after t = k/r, so the mean rate is exact even when
// 1/(r dt) is not a whole number of steps.
Observer::Clock::Clock(double rate, double dt) : period(rate > 0 ? 1.0 / rate : 0.0), dt(dt) {}

void Observer::Clock::restart(uint64_t step) {
  if (period <= 0) {
    next = std::numeric_limits<uint64_t>::max();
    return;
  }
  k = static_cast<uint64_t>(std::floor(static_cast<double>(step) * dt / period + 1e-9));
  advance(step);
}

void Observer::Clock::advance(uint64_t step) {
  if (period <= 0) return;
  do {
    ++k;
    next = static_cast<uint64_t>(std::ceil(static_cast<double>(k) * period / dt - 1e-9));
  } while (next <= step);
}

Observer::Observer(const Engine& e, const RunConfig& rc)
    : rc_(rc),
      dt_(e.dt()),
      vel_(rc.velocity_rate, e.dt()),
      sample_(rc.stress_rate > 0 ? std::max(rc.stress_sample_rate, rc.stress_rate) : 0.0, e.dt()),
      msg_(rc.stress_rate, e.dt()) {
  field_.reset(StressGridSpec::wholeBox(e.state(), rc.stress_cell, rc.kernel_width));
  surface_.reset(rc.surface_bins);
  restart(e);
}

void Observer::restart(const Engine& e) {
  const uint64_t s = e.stepCount();
  vel_.restart(s);
  sample_.restart(s);
  msg_.restart(s);
  window_start_ = s;
  field_.reset(field_.spec);
  surface_.reset(rc_.surface_bins);
}

int Observer::stepsUntilNext(const Engine& e) const {
  const uint64_t s = e.stepCount();
  uint64_t next = std::min({vel_.next, sample_.next, msg_.next});
  uint64_t k = next > s ? next - s : 1;
  return static_cast<int>(std::min<uint64_t>(k, 1u << 30));
}

bool Observer::wantsContacts(const Engine& e, const ObservationSink& sink) const {
  if (rc_.stress_rate <= 0 || !sink.wantStress()) return false;
  const uint64_t target = e.stepCount() + stepsUntilNext(e);
  return target == sample_.next || target == msg_.next;
}

void Observer::observe(const Engine& e, ObservationSink& sink) {
  const uint64_t s = e.stepCount();
  if (s >= vel_.next) {
    sink.intruder(toTwist(e), toPose(e), toWrench(e));
    vel_.advance(s);
  }
  if (rc_.stress_rate <= 0) return;
  const bool want = sink.wantStress();
  // a snapshot at every sample tick, and one closing each message window
  if (s >= sample_.next || s >= msg_.next) {
    if (want) {
      field_.accumulate(e);
      surface_.accumulate(e);
      ++stress_snapshots_;
    }
    if (s >= sample_.next) sample_.advance(s);
  }
  if (s >= msg_.next) {
    if (want && field_.samples > 0) {
      const double window = static_cast<double>(s - window_start_) * dt_;
      sink.stress(toStressGrid(field_.averaged(), e.time(), window),
                  toSurfaceStress(surface_, e.time(), window));
    }
    field_.reset(field_.spec);
    surface_.reset(rc_.surface_bins);
    window_start_ = s;
    msg_.advance(s);
  }
}

}  // namespace granular_drag
