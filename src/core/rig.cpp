// The ROS-free rig (see rig.h): commands, watchdog, pacing, requests and the
// sim loop over the scheduler.  Lockstep advances and sync mode are in
// rig_advance.cpp.
#include "granular_drag/core/rig.h"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>

#include "granular_drag/core/packing.h"

namespace granular_drag {

namespace {

// A rate in sim time as a whole number of steps (>= 1); 0: never.
uint64_t everySteps(double rate, double dt) {
  if (rate <= 0) return 0;
  return std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(1.0 / (rate * dt))));
}

}  // namespace

RigController::RigController(std::unique_ptr<Engine> engine, const OutputRates& rates,
                             const RigSettings& settings, RigOutput& out)
    : engine_(std::move(engine)),
      scheduler_(*engine_, rates,
                 ExtraStops{everySteps(settings.clock_rate, engine_->dt()),
                            everySteps(settings.marker_rate, engine_->dt()), 0}),
      p_(settings),
      out_(out) {
  last_cmd_time_ = engine_->time();
  paused_ = p_.start_paused;
  max_force_ = p_.max_drag_force;
  max_velocity_ = p_.max_drag_velocity;
  updateStats(wallNow(), true);
}

RigController::~RigController() { stop(); }

double RigController::wallNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

void RigController::start() {
  stop_ = false;
  sim_thread_ = std::thread(&RigController::simLoop, this);
}

void RigController::stop() {
  stop_ = true;
  req_cv_.notify_all();
  if (sim_thread_.joinable()) sim_thread_.join();
}

// ---------------------------------------------------------------- any thread
bool RigController::command(DriveMode mode, double value) {
  const double limit = mode == DriveMode::Velocity ? max_velocity_.load() : max_force_.load();
  if (!std::isfinite(value) || std::fabs(value) > limit || mode == DriveMode::Held) {
    ++rejected_;
    return false;
  }
  ++accepted_;
  {
    std::lock_guard<std::mutex> lk(cmd_mu_);
    cmd_pending_ = true;  // the latest command wins
    cmd_mode_ = mode;
    cmd_value_ = value;
    ++cmd_seq_;
  }
  if (p_.sync_mode) {
    std::lock_guard<std::mutex> lk(req_mu_);  // a sync wait sees it (no lost wake-up)
    req_cv_.notify_all();
  }
  return true;
}

void RigController::setWants(bool stress, bool markers) {
  want_stress_ = stress;
  want_markers_ = markers;
}

RigReply RigController::onSim(std::function<RigReply()> fn) {
  auto prom = std::make_shared<std::promise<RigReply>>();
  auto fut = prom->get_future();
  {
    std::lock_guard<std::mutex> lk(req_mu_);
    requests_.push_back([fn, prom] { prom->set_value(fn()); });
  }
  req_cv_.notify_all();
  while (fut.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    if (stop_) return {false, "rig shutting down"};
  }
  return fut.get();
}

RigReply RigController::pause() {
  return onSim([this] {
    cancelAdvance("pause");
    paused_ = true;
    publishClock();
    updateStats(wallNow(), true);
    return RigReply{true, info()};
  });
}

RigReply RigController::resume() {
  return onSim([this] {
    if (!health_error_.empty())  // it would stop again on the same step
      return RigReply{false, "the health guard stopped the rig (" + health_error_ +
                                 "): call reset to start afresh (a new packing; reset keeps the drive, so "
                                 "send a gentler command before resume)\n" +
                                 info()};
    cancelAdvance("resume");
    paused_ = false;
    sync_deadline_ = wallNow() + p_.sync_timeout;
    pace_wall0_ = wallNow();
    pace_sim0_ = engine_->time();
    updateStats(wallNow(), true);
    return RigReply{true, info()};
  });
}

RigReply RigController::step(int k) {
  if (k < 1) return {false, "step count " + std::to_string(k) + " is out of range: valid >= 1"};
  const RigAdvanceResult r = advance(static_cast<uint64_t>(k), RigCommand{});
  if (!r.ok) return {false, r.message};
  return onSim([this, r] {
    updateStats(wallNow(), true);  // stats() shows the steps at once
    return RigReply{true, r.message};
  });
}

RigReply RigController::reset(uint64_t seed) {
  return onSim([this, seed] {
    cancelAdvance("reset");
    const double t_before = engine_->time();
    try {
      engine_->reset(seed);
    } catch (const SceneError& e) {
      return RigReply{false, std::string("reset failed: ") + e.what() + " (the bed is unchanged)"};
    } catch (const PackingCancelled&) {  // the packing's hook said stop (the node: shutting down)
      return RigReply{false, "reset cancelled while packing (the bed is unchanged)"};
    }
    if (engine_->ledgerEnabled()) {  // restart the ledger from the new packing's energy
      engine_->enableLedger(false);
      engine_->enableLedger(true);
    }
    scheduler_.restart(*engine_);
    health_error_.clear();  // a reset clears a health stop
    ++resets_;
    last_cmd_time_ = engine_->time();
    pace_wall0_ = wallNow();
    pace_sim0_ = engine_->time();
    sync_in_period_ = false;
    sync_deadline_ = wallNow() + p_.sync_timeout;
    publishClock();
    updateStats(wallNow(), true);
    char buf[160];
    std::snprintf(buf, sizeof buf, "reset: new packing from seed %llu at sim time %.6g (time before %.6g)",
                  static_cast<unsigned long long>(seed), engine_->time(), t_before);
    out_.log(RigLog::Info, buf);
    std::snprintf(buf, sizeof buf, "\nseed: %llu", static_cast<unsigned long long>(seed));
    return RigReply{true, info() + buf};
  });
}

RigReply RigController::call(std::function<RigReply(const Engine&)> fn) {
  return onSim([this, fn] { return fn(*engine_); });
}

RigReply RigController::tune(const RigTuning& t) {
  return onSim([this, t] {
    const Engine& e = *engine_;
    p_.real_time_factor = t.real_time_factor;
    pace_wall0_ = wallNow();
    pace_sim0_ = e.time();
    p_.max_drag_force = t.max_drag_force;
    p_.max_drag_velocity = t.max_drag_velocity;
    max_force_ = t.max_drag_force;
    max_velocity_ = t.max_drag_velocity;
    if (t.marker_rate != p_.marker_rate) scheduler_.setMarkerEvery(e, everySteps(t.marker_rate, e.dt()));
    p_.marker_rate = t.marker_rate;
    p_.marker_max_wall_rate = t.marker_max_wall_rate;
    p_.marker_contacts = t.marker_contacts;
    if (t.velocity_rate != scheduler_.rates().velocity_rate) scheduler_.setVelocityRate(e, t.velocity_rate);
    updateStats(wallNow(), true);
    return RigReply{true, info()};
  });
}

RigStats RigController::stats() const {
  RigStats s;
  {
    std::lock_guard<std::mutex> lk(stats_mu_);
    s = stats_;
  }
  s.commands_accepted = accepted_;
  s.commands_rejected = rejected_;
  s.advance_commands = advance_commands_;
  s.advances = advances_;
  s.advancing = advancing_;
  s.sync_periods = sync_periods_;
  s.sync_timeouts = sync_timeouts_;
  return s;
}

std::string RigController::info() const {
  char buf[256];
  std::snprintf(buf, sizeof buf, "sim_time: %.17g\nstep: %llu\ndt: %.17g\npaused: %s", engine_->time(),
                static_cast<unsigned long long>(engine_->stepCount()), engine_->dt(),
                paused_ ? "true" : "false");
  return buf;
}

// ---------------------------------------------------------------- sim thread
void RigController::simLoop() {
  publishClock();
  out_.flush(wallNow(), true);
  pace_wall0_ = wallNow();
  pace_sim0_ = engine_->time();
  sync_deadline_ = wallNow() + p_.sync_timeout;
  while (!stop_) {
    {
      std::unique_lock<std::mutex> lk(req_mu_);
      while (!requests_.empty()) {
        auto fn = std::move(requests_.front());
        requests_.pop_front();
        lk.unlock();
        fn();
        out_.flush(wallNow(), true);  // what the request published (e.g. the clock after a reset)
        lk.lock();
      }
      if (adv_) {  // a chunk of the advance, then the requests again
        lk.unlock();
        advanceChunk();
        continue;
      }
      if (paused_) {
        req_cv_.wait_for(lk, std::chrono::milliseconds(50), [this] { return stop_ || !requests_.empty(); });
        lk.unlock();
        applyCommands();
        const double now = wallNow();
        updateStats(now);
        // late subscribers (a node started while paused) see the current time
        if (p_.paused_clock_period > 0 && now - last_paused_clock_wall_ >= p_.paused_clock_period) {
          last_paused_clock_wall_ = now;
          publishClock();
          out_.flush(now, true);
        }
        continue;
      }
    }
    if (p_.sync_mode && !sync_in_period_) {
      if (!syncWait()) continue;  // requests first, or still waiting
      applyCommands();            // this period's command, at its first step boundary
      hold_pending_ = true;       // later ones are for the next period
      sync_in_period_ = true;
    } else if (!p_.sync_mode) {
      applyCommands();
    }
    if (runSteps(kStretch, true, p_.sync_mode) && p_.sync_mode) {
      sync_in_period_ = false;  // the period's sample is out: wait for the reply
      hold_pending_ = false;
      ++sync_periods_;
      sync_deadline_ = wallNow() + p_.sync_timeout;
    }
  }
  if (adv_) finishAdvance(false, true, "rig shutting down");
}
void RigController::applyCommands() {
  Engine& e = *engine_;
  if (!hold_pending_) {
    std::lock_guard<std::mutex> lk(cmd_mu_);
    if (cmd_pending_) {
      cmd_pending_ = false;
      e.command(cmd_mode_, cmd_value_);
      last_cmd_time_ = e.time();
      if (watchdog_tripped_) out_.log(RigLog::Info, "command received: watchdog re-armed");
      watchdog_tripped_ = false;
    }
  }
  if (p_.command_timeout > 0 && !watchdog_tripped_ && e.time() - last_cmd_time_ > p_.command_timeout) {
    watchdog_tripped_ = true;
    e.command(DriveMode::Force, 0.0);
    char buf[128];
    std::snprintf(buf, sizeof buf, "no drag command for %.3g t0 (~command_timeout): drag force set to 0",
                  p_.command_timeout);
    out_.log(RigLog::Warn, buf);
  }
}

// n steps over the scheduler's stops; paced: hold the real-time factor;
// until_intruder: stop after the stop that hands out an intruder sample
// (returns true then).  It also returns early, between two stops or, paced,
// out of its wait for the wall clock, when a request is queued: at a low
// real-time factor a stretch is minutes of wall time (rtf 0.02: a step of
// the default scene is 4.5 s), and pause, reset, save_checkpoint or a
// parameter change waited it out.  Nothing is lost: the pacing is by
// target time, and the sim loop serves the request and goes on.
bool RigController::runSteps(uint64_t n, bool paced, bool until_intruder) {
  Engine& e = *engine_;
  bool sample = false;
  const auto requested = [this] { return stop_ || !requests_.empty(); };  // under req_mu_
  bool stepped = false;
  while (n > 0 && !stop_) {
    // Paced: first wait until the sim time reached is due on the wall
    // clock, so that a call that follows an interrupted wait does not run
    // ahead.
    if (paced && p_.real_time_factor > 0) {
      const double now = wallNow();
      const double target = pace_wall0_ + (e.time() - pace_sim0_) / p_.real_time_factor;
      if (target > now) {
        out_.flush(now, true);  // nothing waits while the sim sleeps
        // a second at most, then the target again: at a tiny real-time
        // factor (1e-12) the target is 1e12 s away, beyond the clock's
        // nanoseconds, and the wait had overflowed into none at all (the rig
        // ran as fast as it could)
        const double wake = std::min(target, now + 1.0);
        const auto until = std::chrono::steady_clock::time_point(
            std::chrono::duration_cast<std::chrono::steady_clock::duration>(
                std::chrono::duration<double>(wake)));
        std::unique_lock<std::mutex> lk(req_mu_);
        if (req_cv_.wait_until(lk, until, requested)) break;  // a request (or stop) first
        if (wake < target) continue;                          // not due yet
      } else if (now - target > 0.5) {                        // cannot keep up: do not burst to catch up
        pace_wall0_ = now;
        pace_sim0_ = e.time();
      }
    }
    // a queued request ends the call after its first stop (every call makes
    // progress however many requests come)
    if (stepped) {
      std::lock_guard<std::mutex> lk(req_mu_);
      if (requested()) break;
    }
    // a display draws a few tens of frames a second: snapshots closer than
    // 1/marker_max_wall_rate of wall time are skipped (as fast as possible,
    // marker_rate alone would ask for thousands a second)
    const double stop_wall = wallNow();
    Wants wants;
    wants.stress = want_stress_;
    wants.markers =
        want_markers_ && !marker_busy_ && stop_wall - last_marker_wall_ >= 1.0 / p_.marker_max_wall_rate;
    wants.marker_contacts = wants.markers && p_.marker_contacts;
    StopEvents ev;
    try {
      ev = scheduler_.advance(e, wants, n);
    } catch (const HealthError& err) {
      // The engine stopped itself: pause, report, keep serving requests
      // (reset clears it).  Nothing of this stop is handed out.
      out_.log(RigLog::Error, std::string(err.what()) +
                                  "; the rig is paused (call reset to start afresh (a new packing; reset "
                                  "keeps the drive, so send a gentler command before resume))");
      paused_ = true;
      health_error_ = err.what();
      updateStats(wallNow(), true);
      out_.flush(wallNow(), true);
      return false;
    }
    n -= ev.steps;
    const double now = wallNow();  // one reading for the tick, the stats and the pacing
    // The stop's messages carry its sim time: /clock is published first.
    // (That is all a publisher can do: ROS 1 carries each topic over its
    // own connection, so a subscriber may still handle a message before the
    // tick sent ahead of it; README, "/clock".)  The wall cap thins only the
    // ticks between outputs.
    if (ev.intruder || ev.stress || ev.marker) {
      if (last_clock_sim_ < e.time()) clockAt(now);
    } else if (ev.clock) {
      clockTick(now);
    }
    if (ev.intruder) {
      out_.intruder(scheduler_.intruderSample());
      sample = true;
    }
    if (ev.stress) out_.stress(scheduler_.stressWindow());
    if (ev.marker) {
      if (wants.marker_contacts) ++pressure_records_;
      last_marker_wall_ = stop_wall;
      ++marker_snapshots_;
      marker_busy_ = true;
      out_.markers(e, wants.marker_contacts);
    }
    applyCommands();  // the watchdog
    updateStats(now);
    if (until_intruder && sample) n = 0;  // the sync period ends on its sample
    stepped = true;
    out_.flush(now, false);
  }
  out_.flush(wallNow(), true);
  return sample;
}

// The timed clock tick.  As fast as possible (real_time_factor 0) the
// default scene advances ~1000 t0 a wall second, i.e. ~10^4 ticks a second
// at clock_rate 10/t0: more than any sim-time consumer can use.  Like
// Gazebo's pub_clock_frequency, ticks closer than 1/clock_max_wall_rate of
// wall time are left out (time still advances: the next tick carries it).
// At real_time_factor 1 and the defaults the cap never acts.  Pause, single
// steps and resets always tick.
void RigController::clockTick(double now) {
  if (now - last_clock_wall_ < 1.0 / p_.clock_max_wall_rate) return;
  clockAt(now);
}

void RigController::clockAt(double now) {
  last_clock_wall_ = now;
  publishClock();
}

void RigController::publishClock() {
  last_clock_sim_ = engine_->time();
  out_.clock(last_clock_sim_);
}

// force: now, and measure the rates from here (after a request).
void RigController::updateStats(double now, bool force) {
  if (force) stats_wall_ = 0;
  if (now - stats_wall_ < 0.5 && stats_wall_ > 0) return;
  const Engine& e = *engine_;
  RigStats st;
  st.sim_time = e.time();
  st.dt = e.dt();
  st.step = e.stepCount();
  const double dw = now - stats_wall_;
  if (stats_wall_ > 0 && dw > 0) {
    st.rtf_measured = (e.time() - stats_sim_) / dw;
    st.particle_steps_per_s = static_cast<double>(e.stepCount() - stats_steps_) * e.state().n_grains / dw;
  }
  st.max_overlap = e.currentMaxOverlap();
  st.max_overlap_seen = e.maxOverlapSeen();
  st.ledger = e.ledgerEnabled();
  if (st.ledger) {
    const EnergyLedger L = e.energy();
    st.energy_residual = L.residual();
    st.energy_relative_residual = L.relativeResidual();
  }
  st.mode = toString(e.driveMode());
  st.command = e.driveCommand();
  st.real_time_factor = p_.real_time_factor;
  st.velocity_rate = scheduler_.rates().velocity_rate;
  st.paused = paused_;
  st.watchdog_tripped = watchdog_tripped_;
  st.stress_snapshots = scheduler_.stressSnapshots();
  st.stress_messages = scheduler_.stressWindows();
  st.marker_snapshots = marker_snapshots_;
  st.pressure_records = pressure_records_;
  st.resets = resets_;
  st.health_error = health_error_;
  if (st.paused) {  // no interval to measure while paused
    st.rtf_measured = 0;
    st.particle_steps_per_s = 0;
  }
  stats_wall_ = now;
  stats_sim_ = e.time();
  stats_steps_ = e.stepCount();
  std::lock_guard<std::mutex> lk(stats_mu_);
  stats_ = st;
}

}  // namespace granular_drag
