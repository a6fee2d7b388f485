// The ROS-free rig's lockstep half (see rig.h, "advance"): one advance of k
// steps with a command applied at the boundary before the first, run on the
// sim thread in stretches of at most kStretch steps so that requests, cancels
// and the clock are served in between; and sync mode's wait between two
// control periods.  The rest of the rig is rig.cpp.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <future>

#include "granular_drag/core/rig.h"

namespace granular_drag {

std::string commandRefusal(DriveMode mode, double value, double limit) {
  const bool vel = mode == DriveMode::Velocity;
  const std::string lim = formatParamNumber(limit);
  return std::string(vel ? "velocity" : "force") + " command " + formatParamNumber(value) +
         " rejected: valid finite values in [-" + lim + ", " + lim + "] " + (vel ? "d/t0" : "kn d");
}

std::string RigController::checkAdvance(uint64_t k, const RigCommand& cmd) const {
  char buf[200];
  if (k < 1) {
    if (p_.max_advance_steps == 0) return "steps = 0 is out of range: valid >= 1";
    std::snprintf(buf, sizeof buf, "steps = 0 is out of range: valid 1 .. %llu (~max_step_count)",
                  static_cast<unsigned long long>(p_.max_advance_steps));
    return buf;
  }
  if (p_.max_advance_steps > 0 && k > p_.max_advance_steps) {
    std::snprintf(buf, sizeof buf,
                  "steps = %llu is above the bound of one call: valid 1 .. %llu (~max_step_count)",
                  static_cast<unsigned long long>(k), static_cast<unsigned long long>(p_.max_advance_steps));
    return buf;
  }
  if (cmd.set && cmd.mode != DriveMode::Held) {
    const double limit = cmd.mode == DriveMode::Velocity ? p_.max_drag_velocity : p_.max_drag_force;
    if (!std::isfinite(cmd.value) || std::fabs(cmd.value) > limit)
      return commandRefusal(cmd.mode, cmd.value, limit);
  }
  return "";
}

std::future<RigAdvanceResult> RigController::advanceAsync(uint64_t k, const RigCommand& cmd,
                                                          std::shared_ptr<RigAdvanceHandle> handle) {
  auto prom = std::make_shared<std::promise<RigAdvanceResult>>();
  auto fut = prom->get_future();
  const std::string bad = checkAdvance(k, cmd);
  if (!bad.empty() && cmd.set) ++rejected_;
  if (!handle) handle = std::make_shared<RigAdvanceHandle>();
  {
    std::lock_guard<std::mutex> lk(req_mu_);
    requests_.push_back([this, k, cmd, handle, prom, bad] {
      // a refusal carries the state as it is, as every other reply does
      auto refuse = [&](const std::string& why) {
        RigAdvanceResult r = snapshot();
        r.message = why + "\n" + info();
        prom->set_value(r);
      };
      if (!bad.empty()) return refuse(bad);
      if (adv_) return refuse("another advance is running (cancel it, or pause)");
      if (!health_error_.empty())
        return refuse("the health guard stopped the rig (" + health_error_ +
                      "): call reset to start afresh (a new packing; reset keeps the drive, so send a "
                      "gentler command before resume)");
      if (!paused_) return refuse("not paused: call pause first");
      Engine& e = *engine_;
      applyCommands();  // what came by topic first: the advance's own command wins
      if (cmd.set) {
        e.command(cmd.mode, cmd.mode == DriveMode::Held ? 0.0 : cmd.value);
        ++advance_commands_;
        last_cmd_time_ = e.time();
        if (watchdog_tripped_) out_.log(RigLog::Info, "command received: watchdog re-armed");
        watchdog_tripped_ = false;
      }
      adv_ = std::make_unique<Active>();
      adv_->total = k;
      adv_->step0 = e.stepCount();
      adv_->handle = handle;
      adv_->reply = prom;
      advancing_ = true;
      hold_pending_ = true;
    });
  }
  req_cv_.notify_all();
  return fut;
}

RigAdvanceResult RigController::wait(std::future<RigAdvanceResult>& fut) {
  while (fut.wait_for(std::chrono::milliseconds(50)) != std::future_status::ready) {
    if (stop_) {
      RigAdvanceResult r;
      r.message = "rig shutting down";
      return r;
    }
  }
  return fut.get();
}

RigAdvanceResult RigController::advance(uint64_t k, const RigCommand& cmd,
                                        std::shared_ptr<RigAdvanceHandle> handle) {
  auto fut = advanceAsync(k, cmd, std::move(handle));
  return wait(fut);
}

// Sync mode, between two periods: waits (serving requests) until a command
// came after the last period's end, or the timeout -- but never before the
// first command of all: the rig does not move while a controller connects,
// however long that takes (it had advanced a period every ~sync_timeout
// from start-up).
bool RigController::syncWait() {
  const bool commanded = cmd_seq_ != 0;
  {
    std::unique_lock<std::mutex> lk(req_mu_);
    const auto ready = [this] { return stop_ || !requests_.empty() || cmd_seq_ != sync_seen_seq_; };
    const double left = commanded ? sync_deadline_ - wallNow() : 0.1;
    if (!ready() && left > 0) req_cv_.wait_for(lk, std::chrono::duration<double>(std::min(left, 0.1)), ready);
    if (stop_ || !requests_.empty()) return false;
  }
  if (cmd_seq_ != sync_seen_seq_) {
    sync_seen_seq_ = cmd_seq_;
    return true;
  }
  const double now = wallNow();
  if (!commanded || now < sync_deadline_) {
    updateStats(now);
    return false;
  }
  ++sync_timeouts_;
  if (now - sync_last_log_ > 5.0) {
    char buf[200];
    std::snprintf(
        buf, sizeof buf,
        "sync mode: no command within ~sync_timeout = %g s at sim time %.6g: advancing one period with the "
        "last command (%llu timeouts so far)",
        p_.sync_timeout, engine_->time(), static_cast<unsigned long long>(sync_timeouts_));
    out_.log(RigLog::Warn, buf);
    sync_last_log_ = now;
  }
  return true;
}

// The engine's state for an advance's reply or progress.
RigAdvanceResult RigController::snapshot() const {
  const Engine& e = *engine_;
  RigAdvanceResult r;
  r.sim_time = e.time();
  r.step = e.stepCount();
  r.intruder = e.intruder();
  r.mode = toString(e.driveMode());
  r.command = e.driveCommand();
  if (adv_) r.steps_done = e.stepCount() - adv_->step0;
  return r;
}

// At most kStretch steps of the running advance; its end, a cancel or a health stop answers it.
void RigController::advanceChunk() {
  Active& a = *adv_;
  if (a.handle->cancelRequested()) return cancelAdvance("its caller");
  const uint64_t done = engine_->stepCount() - a.step0;
  runSteps(std::min<uint64_t>(kStretch, a.total - done), false);
  if (!health_error_.empty())
    return finishAdvance(false, false, "the health guard stopped the rig (" + health_error_ + ")");
  if (stop_) return finishAdvance(false, true, "rig shutting down");
  if (engine_->stepCount() - a.step0 >= a.total) {
    publishClock();
    return finishAdvance(true, false, "");
  }
  const RigAdvanceResult p = snapshot();
  std::lock_guard<std::mutex> lk(a.handle->mu_);
  a.handle->progress_ = p;
}

void RigController::finishAdvance(bool ok, bool cancelled, const std::string& why) {
  RigAdvanceResult r = snapshot();
  r.ok = ok;
  r.cancelled = cancelled;
  char buf[128];
  std::snprintf(buf, sizeof buf, "%llu of %llu steps", static_cast<unsigned long long>(r.steps_done),
                static_cast<unsigned long long>(adv_->total));
  r.message = (why.empty() ? std::string("done: ") : why + " after ") + buf + "\n" + info();
  {
    std::lock_guard<std::mutex> lk(adv_->handle->mu_);
    adv_->handle->progress_ = r;
  }
  auto reply = adv_->reply;
  adv_.reset();
  hold_pending_ = false;
  ++advances_;
  advancing_ = false;
  updateStats(wallNow(), !ok);  // a cancel or a stop: at once; else on the usual half-second
  out_.flush(wallNow(), true);  // the end's clock goes out before the reply
  reply->set_value(r);
}

void RigController::cancelAdvance(const char* by) {
  if (adv_) finishAdvance(false, true, std::string("cancelled by ") + by);
}

// The pending command, then the watchdog.

}  // namespace granular_drag
