#include "granular_drag/io/observer.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace granular_drag {

namespace {
uint64_t every(double rate, double dt) {
  if (rate <= 0) return std::numeric_limits<uint64_t>::max() / 4;
  return std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(1.0 / (rate * dt))));
}
uint64_t nextMultiple(uint64_t step, uint64_t k) { return (step / k + 1) * k; }
}  // namespace

Observer::Observer(const Engine& e, const RunConfig& rc) : rc_(rc), dt_(e.dt()) {
  vel_every_ = every(rc.velocity_rate, dt_);
  msg_every_ = every(rc.stress_rate, dt_);
  sample_every_ = std::min(every(rc.stress_sample_rate, dt_), msg_every_);
  field_.reset(StressGridSpec::wholeBox(e.state(), rc.stress_cell, rc.kernel_width));
  surface_.reset(rc.surface_bins);
  restart(e);
}

void Observer::restart(const Engine& e) {
  const uint64_t s = e.stepCount();
  next_vel_ = nextMultiple(s, vel_every_);
  next_sample_ = nextMultiple(s, sample_every_);
  next_msg_ = rc_.stress_rate > 0 ? nextMultiple(s, msg_every_) : std::numeric_limits<uint64_t>::max();
  window_start_ = s;
  field_.reset(field_.spec);
  surface_.reset(rc_.surface_bins);
}

int Observer::stepsUntilNext(const Engine& e) const {
  const uint64_t s = e.stepCount();
  uint64_t next = std::min(next_vel_, rc_.stress_rate > 0 ? std::min(next_sample_, next_msg_) : next_vel_);
  uint64_t k = next > s ? next - s : 1;
  return static_cast<int>(std::min<uint64_t>(k, 1u << 30));
}

bool Observer::wantsContacts(const Engine& e, const ObservationSink& sink) const {
  if (rc_.stress_rate <= 0 || !sink.wantStress()) return false;
  const uint64_t target = e.stepCount() + stepsUntilNext(e);
  return target == next_sample_ || target == next_msg_;
}

void Observer::observe(const Engine& e, ObservationSink& sink) {
  const uint64_t s = e.stepCount();
  if (s >= next_vel_) {
    sink.intruder(toTwist(e), toPose(e), toWrench(e));
    next_vel_ = nextMultiple(s, vel_every_);
  }
  if (rc_.stress_rate <= 0) return;
  const bool want = sink.wantStress();
  if (s >= next_sample_) {
    if (want) {
      field_.accumulate(e);
      surface_.accumulate(e);
      ++stress_snapshots_;
    }
    next_sample_ = nextMultiple(s, sample_every_);
  }
  if (s >= next_msg_) {
    if (want && field_.samples > 0) {
      const double window = static_cast<double>(s - window_start_) * dt_;
      sink.stress(toStressGrid(field_.averaged(), e.time(), window),
                  toSurfaceStress(surface_, e.time(), window));
    }
    field_.reset(field_.spec);
    surface_.reset(rc_.surface_bins);
    window_start_ = s;
    next_msg_ = nextMultiple(s, msg_every_);
  }
}

}  // namespace granular_drag
