// RigController: the simulated drag rig without ROS.  It owns the engine and
// the scheduler on a sim thread of its own and is what the ROS shell
// (src/ros/node/drag_node.*) wraps, as costmap_2d's ROS wrapper wraps its
// ROS-free costmap:
//   commands   command(mode, value) from any thread, checked against the
//              rig's limits; the latest is applied by Engine::command at the
//              next step boundary.  The watchdog sets the drag force to 0
//              when no command came for command_timeout of sim time.
//   pacing     holds real_time_factor (sim t0 per wall second; 0 as fast as
//              possible); a rig that cannot keep up does not burst to catch up.
//   requests   pause / resume / step k / reset / call(fn) run on the sim
//              thread between two steps; the caller waits for the reply.
//   advances   advance(k, command) (lockstep, rig_advance below): the command
//              is applied on the sim thread at the step boundary before the
//              first of the k steps; the k steps run in chunks of at most 32
//              steps with requests served between chunks, so pause / resume /
//              reset (which cancel it), call() and stats() never wait for a
//              long advance.  Topic commands that arrive meanwhile wait for
//              the next boundary.
//   sync mode  (settings.sync_mode) running, the rig advances one control
//              period (up to the next intruder sample) only after a command
//              arrived since the last period ended, or sync_timeout wall
//              seconds later (logged, counted).
//   loop       stretches of at most 32 steps, each a Scheduler::advance()
//              with what is wanted now; what falls due goes to a RigOutput.
// Health: a HealthError from the engine pauses the rig and is reported in
// stats(); reset() clears it.  Tested without ROS (tests/unit/test_rig.cpp).
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <future>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/scheduler.h"

namespace granular_drag {

// The rig's settings, and the defaults of the node's parameters of the same
// names (io/node_params.h takes them from here: each default is written
// once).
struct RigSettings {
  double real_time_factor = 1.0;        // sim t0 per wall second; 0: as fast as possible
  double command_timeout = 0.0;         // sim t0 without a valid command -> force 0; 0: off
  double max_drag_force = 0.1;          // |force command| accepted [kn d] (the scene's drag_force range)
  double max_drag_velocity = 10.0;      // |velocity command| accepted [d/t0]
  double clock_rate = 10.0;             // clock ticks per t0 of sim time
  double clock_max_wall_rate = 1000.0;  // at most this many timed ticks per wall second [Hz]
  double marker_rate = 5.0;             // marker snapshots per t0 of sim time
  double marker_max_wall_rate = 30.0;   // at most this many marker snapshots per wall second [Hz]
  bool marker_contacts = false;         // marker snapshots need the step's contacts (pressure colours)
  bool start_paused = false;
  uint64_t max_advance_steps = 0;    // bound on one advance()'s steps; 0: none
  bool sync_mode = false;            // running: one period per command (see above)
  double sync_timeout = 1.0;         // wall s a sync period waits for its command
  double paused_clock_period = 0.2;  // while paused, the clock repeats every this many wall s; 0: never
};

// A drive command carried by an advance (lockstep): applied at the step
// boundary before its first step.  set false: keep the current drive.
struct RigCommand {
  bool set = false;
  DriveMode mode = DriveMode::Force;
  double value = 0;  // force [kn d] or velocity [d/t0]; ignored for Held
};

// What an advance reports at its end (and, as far as it got, on the way).
struct RigAdvanceResult {
  bool ok = false;
  bool cancelled = false;  // by its caller, pause, resume or reset
  std::string message;
  uint64_t steps_done = 0;
  double sim_time = 0;  // [t0]
  uint64_t step = 0;    // the engine's step count
  IntruderState intruder{};
  std::string mode = "force";  // the drive at the end
  double command = 0;          // its value (force [kn d] or velocity [d/t0])
};

// The caller's side of a running advance: cancel it; read its progress.
class RigAdvanceHandle {
 public:
  void cancel() { cancel_ = true; }
  bool cancelRequested() const { return cancel_; }
  RigAdvanceResult progress() const {
    std::lock_guard<std::mutex> lk(mu_);
    return progress_;
  }

 private:
  friend class RigController;
  std::atomic<bool> cancel_{false};
  mutable std::mutex mu_;
  RigAdvanceResult progress_;  // steps_done, sim_time, step, intruder so far
};

// What may change while the rig runs (RigController::tune; the node's
// dynamic_reconfigure).  The caller validates the values.  The defaults
// are RigSettings' and OutputRates', not written again.
struct RigTuning {
  double real_time_factor = RigSettings{}.real_time_factor;
  double max_drag_force = RigSettings{}.max_drag_force, max_drag_velocity = RigSettings{}.max_drag_velocity;
  double marker_rate = RigSettings{}.marker_rate, marker_max_wall_rate = RigSettings{}.marker_max_wall_rate;
  bool marker_contacts = RigSettings{}.marker_contacts;
  double velocity_rate = OutputRates{}.velocity_rate;  // intruder samples per t0 (the scheduler's stream)
};

// How a force or velocity command that is not finite or beyond +-limit is
// refused, by advance(), step and the node's drag topics alike, the value as
// sent (%g had shown 0.1000001 as 0.1, against a bound of 0.1): "force
// command 0.1000001 rejected: valid finite values in [-0.1, 0.1] kn d".
std::string commandRefusal(DriveMode mode, double value, double limit);

enum class RigLog { Info, Warn, Error };

// Where the rig's results go; every call is on the sim thread, in sim-time
// order.  The ROS shell publishes them; a test records them.
class RigOutput {
 public:
  virtual ~RigOutput() = default;
  virtual void intruder(const IntruderSample& s) = 0;
  virtual void stress(const StressWindow& w) = 0;
  virtual void clock(double sim_time) = 0;
  // A marker snapshot of the engine as it stands (contacts: the last step's
  // contacts are recorded).  The rig takes no other until markerDelivered().
  virtual void markers(const Engine& e, bool contacts) = 0;
  // A hand-over point: `force` before the sim sleeps and at the end of every
  // stretch or request; otherwise after every stop (batch as you like).
  virtual void flush(double wall_now, bool force) = 0;
  virtual void log(RigLog level, const std::string& text) = 0;
};

// Copied out of the sim thread (every 0.5 s of wall time, and after every request).
struct RigStats {
  double sim_time = 0, dt = 0;
  uint64_t step = 0;
  double rtf_measured = 0, particle_steps_per_s = 0;
  double max_overlap = 0, max_overlap_seen = 0;
  double energy_residual = 0, energy_relative_residual = 0;
  bool ledger = false;
  std::string mode = "force";
  double command = 0;
  double real_time_factor = 0;  // the target now (tune() changes it)
  double velocity_rate = 0;     // intruder samples per t0 now
  bool paused = false;
  bool watchdog_tripped = false;
  uint64_t stress_snapshots = 0, stress_messages = 0, marker_snapshots = 0, pressure_records = 0;
  uint64_t resets = 0;
  uint64_t commands_accepted = 0, commands_rejected = 0;
  uint64_t advance_commands = 0;  // commands applied by advances (one per advance that carries one)
  uint64_t advances = 0;          // advances finished (done, cancelled or stopped)
  bool advancing = false;         // an advance is running
  uint64_t sync_periods = 0, sync_timeouts = 0;
  std::string health_error;  // set when the health guard stopped the engine; cleared by reset
};

struct RigReply {
  bool ok = true;
  std::string message;
};

class RigController {
 public:
  RigController(std::unique_ptr<Engine> engine, const OutputRates& rates, const RigSettings& settings,
                RigOutput& out);
  ~RigController();  // stops the sim thread
  RigController(const RigController&) = delete;
  RigController& operator=(const RigController&) = delete;

  void start();  // the sim thread
  void stop();   // stops and joins it; pending requests answer "shutting down"

  // ---- any thread
  // false (and counted as rejected) unless finite and within the limits.
  bool command(DriveMode mode, double value);
  void setWants(bool stress, bool markers);  // subscriber interest
  void markerDelivered() { marker_busy_ = false; }
  RigReply pause();
  RigReply resume();
  RigReply step(int k);  // only while paused: exactly k steps (advance(k) without a command)
  // Only while paused and not stopped by the health guard: applies cmd at the
  // next step boundary, then runs exactly k steps (1 <= k <= max_advance_steps)
  // and returns the state at the end.  One at a time (another one running:
  // refused).  Cancelled by handle->cancel(), pause, resume or reset (then
  // ok false, cancelled true, and the state where it stopped).
  RigAdvanceResult advance(uint64_t k, const RigCommand& cmd,
                           std::shared_ptr<RigAdvanceHandle> handle = nullptr);
  // The same without waiting: the reply comes through the future.
  std::future<RigAdvanceResult> advanceAsync(uint64_t k, const RigCommand& cmd,
                                             std::shared_ptr<RigAdvanceHandle> handle = nullptr);
  // Waits for an advanceAsync() reply; "rig shutting down" if the rig stops first.
  RigAdvanceResult wait(std::future<RigAdvanceResult>& f);
  // Checks k and cmd as advance() does: "" or what is wrong (a value out of
  // range in commandRefusal's words).
  std::string checkAdvance(uint64_t k, const RigCommand& cmd) const;
  RigReply reset(uint64_t seed);  // a new packing; time keeps running
  // Runs fn on the sim thread between two steps (e.g. saving a checkpoint).
  RigReply call(std::function<RigReply(const Engine&)> fn);
  // Applies t between two steps (pacing restarts from now; the intruder and
  // marker streams from the current step).
  RigReply tune(const RigTuning& t);
  RigStats stats() const;
  double maxDragForce() const { return max_force_; }
  double maxDragVelocity() const { return max_velocity_; }
  const RigSettings& settings() const { return p_; }
  // The engine: read it before start() only (afterwards it is the sim thread's).
  const Engine& engine() const { return *engine_; }

 private:
  static constexpr uint64_t kStretch = 32;  // steps between two looks at commands and requests
  static double wallNow();                  // [s], steady clock
  RigReply onSim(std::function<RigReply()> fn);
  void simLoop();
  void applyCommands();
  bool runSteps(uint64_t n, bool paced, bool until_intruder = false);  // true: ended on an intruder sample
  void advanceChunk();
  void finishAdvance(bool ok, bool cancelled, const std::string& why);
  void cancelAdvance(const char* by);
  RigAdvanceResult snapshot() const;
  bool syncWait();                  // sync mode: true when the next period may start
  void clockTick(double wall_now);  // a tick unless the wall cap says it is too soon
  void clockAt(double wall_now);    // a tick now
  void publishClock();              // /clock at the engine's time
  void updateStats(double wall_now, bool force = false);
  std::string info() const;

  std::unique_ptr<Engine> engine_;
  Scheduler scheduler_;
  RigSettings p_;
  RigOutput& out_;

  // commands from any thread (cmd_mu_)
  std::mutex cmd_mu_;
  bool cmd_pending_ = false;
  DriveMode cmd_mode_ = DriveMode::Force;
  double cmd_value_ = 0;
  std::atomic<uint64_t> accepted_{0}, rejected_{0};
  std::atomic<uint64_t> cmd_seq_{0};  // accepted topic commands (sync mode waits for a new one)
  std::atomic<double> max_force_{10.0}, max_velocity_{10.0};  // the command limits (tune() changes them)

  std::atomic<bool> want_stress_{false}, want_markers_{false}, marker_busy_{false};

  // requests run on the sim thread (req_mu_)
  std::mutex req_mu_;
  std::condition_variable req_cv_;
  std::deque<std::function<void()>> requests_;
  std::atomic<bool> stop_{false};

  // sim thread only
  bool paused_ = false;
  double last_cmd_time_ = 0;  // sim time of the last valid command
  bool watchdog_tripped_ = false;
  double pace_wall0_ = 0, pace_sim0_ = 0;
  double last_clock_sim_ = -1e300;  // the sim time /clock last said
  double last_clock_wall_ = -1e300, last_marker_wall_ = -1e300, last_paused_clock_wall_ = -1e300;
  double stats_wall_ = 0, stats_sim_ = 0;
  uint64_t stats_steps_ = 0;
  uint64_t marker_snapshots_ = 0, pressure_records_ = 0, resets_ = 0;
  std::string health_error_;
  // the running advance (sim thread only)
  struct Active {
    uint64_t total = 0;
    uint64_t step0 = 0;  // the engine's step count at its start
    std::shared_ptr<RigAdvanceHandle> handle;
    std::shared_ptr<std::promise<RigAdvanceResult>> reply;
  };
  std::unique_ptr<Active> adv_;
  bool hold_pending_ = false;  // topic commands wait for the next boundary (advance, sync period)
  // counters stats() reads as they are (no wait for the next stats copy)
  std::atomic<uint64_t> advance_commands_{0}, advances_{0};
  std::atomic<bool> advancing_{false};
  // sync mode (sim thread only)
  bool sync_in_period_ = false;
  uint64_t sync_seen_seq_ = 0;
  double sync_deadline_ = 0, sync_last_log_ = -1e300;
  std::atomic<uint64_t> sync_periods_{0}, sync_timeouts_{0};

  mutable std::mutex stats_mu_;
  RigStats stats_;

  std::thread sim_thread_;
};

}  // namespace granular_drag
