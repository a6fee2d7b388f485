// The run loop's schedule (see scheduler.h).
#include "granular_drag/core/scheduler.h"

#include <algorithm>
#include <cmath>

namespace granular_drag {

namespace {
constexpr uint64_t kNever = std::numeric_limits<uint64_t>::max();
}

Scheduler::Stream::Stream(double rate, double dt) : period(rate > 0 ? 1.0 / rate : 0.0), dt(dt) {}

void Scheduler::Stream::restart(uint64_t step) {
  if (period <= 0) {
    next = kNever;
    return;
  }
  k = static_cast<uint64_t>(std::floor(static_cast<double>(step) * dt / period + 1e-9));
  advance(step);
}

void Scheduler::Stream::advance(uint64_t step) {
  if (period <= 0) return;
  do {
    ++k;
    // a period of more steps than a uint64 counts (a rate of ~1e-18 /t0 or
    // less, inside the keys' ranges) is never due: the cast would wrap
    const double at = std::ceil(static_cast<double>(k) * period / dt - 1e-9);
    if (!(at < 1.8e19)) {
      next = kNever;
      return;
    }
    next = static_cast<uint64_t>(at);
  } while (next <= step);
}

uint64_t Scheduler::nextMultiple(uint64_t step, uint64_t every) {
  return every == 0 ? kNever : (step / every + 1) * every;
}

Scheduler::Scheduler(const Engine& e, const OutputRates& rates, const ExtraStops& stops)
    : rates_(rates),
      stops_(stops),
      dt_(e.dt()),
      origin_(e.stepCount()),
      vel_(rates.velocity_rate, e.dt()),
      sample_(rates.stress_rate > 0 ? std::max(rates.stress_sample_rate, rates.stress_rate) : 0.0, e.dt()),
      msg_(rates.stress_rate, e.dt()) {
  field_.reset(StressGridSpec::wholeBox(e.state(), rates.stress_cell, rates.kernel_width),
               rates.stress_method);
  next_clock_ = nextMultiple(origin_, stops_.clock_every);
  next_marker_ = nextMultiple(origin_, stops_.marker_every);
  next_ckpt_ = stops_.checkpoint_every ? origin_ + stops_.checkpoint_every : kNever;
  restart(e);
}

void Scheduler::restart(const Engine& e) {
  const uint64_t s = e.stepCount();
  vel_.restart(s);
  sample_.restart(s);
  msg_.restart(s);
  window_start_ = s;
  last_snapshot_step_ = s;
  covered_steps_ = 0;
  field_.reset(field_.spec);
  surface_.reset(rates_.surface_bins);
  next_clock_ = nextMultiple(s, stops_.clock_every);
  next_marker_ = nextMultiple(s, stops_.marker_every);
  if (stops_.checkpoint_every) next_ckpt_ = origin_ + nextMultiple(s - origin_, stops_.checkpoint_every);
}

void Scheduler::setVelocityRate(const Engine& e, double rate) {
  rates_.velocity_rate = rate;
  vel_ = Stream(rate, dt_);
  vel_.restart(e.stepCount());
}

void Scheduler::setMarkerEvery(const Engine& e, uint64_t every) {
  stops_.marker_every = every;
  next_marker_ = nextMultiple(e.stepCount(), every);
}

uint64_t Scheduler::stepsToNextStop(const Engine& e) const {
  const uint64_t s = e.stepCount();
  const uint64_t next = std::min({vel_.next, sample_.next, msg_.next, next_clock_, next_marker_, next_ckpt_});
  if (next == kNever) return uint64_t{1} << 30;  // nothing scheduled: run in long stretches
  return next > s ? next - s : 1;
}

StopEvents Scheduler::advance(Engine& e, const Wants& wants, uint64_t max_steps) {
  StopEvents ev;
  if (max_steps == 0) {
    ev.limit = true;
    return ev;
  }
  const uint64_t s0 = e.stepCount();
  const uint64_t k = std::min(stepsToNextStop(e), max_steps);
  const uint64_t s = s0 + k;
  const bool stress_on = rates_.stress_rate > 0;
  const bool snapshot_due = stress_on && (s == sample_.next || s == msg_.next);
  ev.marker_due = s == next_marker_;
  ev.marker = ev.marker_due && wants.markers;
  ev.contacts = (snapshot_due && wants.stress) || (ev.marker && wants.marker_contacts);
  e.step(static_cast<int>(k), ev.contacts);
  ev.steps = k;
  ev.limit = k == max_steps;

  if (s >= vel_.next) {
    intruder_.time = e.time();
    intruder_.state = e.intruder();
    ev.intruder = true;
    vel_.advance(s);
  }
  if (stress_on) {
    if (s >= sample_.next || s >= msg_.next) {
      if (wants.stress) {
        field_.accumulate(e);
        surface_.accumulate(e);
        ++stress_snapshots_;
        covered_steps_ += s - last_snapshot_step_;  // a snapshot stands for the time since the last one
      }
      last_snapshot_step_ = s;
      if (s >= sample_.next) sample_.advance(s);
    }
    if (s >= msg_.next) {
      if (field_.samples > 0) {
        window_.time = e.time();
        // the sim time the averaged snapshots cover: the whole window unless
        // some were skipped (nobody subscribed for part of it)
        window_.length = static_cast<double>(covered_steps_) * dt_;
        window_.samples = field_.samples;
        field_.closeWindowInto(window_.grid);  // reuses the window's buffers; resets the field
        window_.surface = surface_;
        ev.stress = true;
        ++stress_windows_;
      } else {
        field_.reset(field_.spec);
      }
      surface_.reset(rates_.surface_bins);
      window_start_ = s;
      covered_steps_ = 0;
      msg_.advance(s);
    }
  }
  if (s >= next_clock_) {
    ev.clock = true;
    next_clock_ = nextMultiple(s, stops_.clock_every);
  }
  if (ev.marker_due) next_marker_ = nextMultiple(s, stops_.marker_every);
  if (s >= next_ckpt_) {
    ev.checkpoint = true;
    next_ckpt_ = origin_ + nextMultiple(s - origin_, stops_.checkpoint_every);
  }
  return ev;
}

}  // namespace granular_drag
