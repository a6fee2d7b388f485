// The ROS-free rig (core/rig.h): commands reach the engine at the next step
// boundary and only when valid, the watchdog trips and re-arms, step K runs
// exactly K steps and only while paused, reset keeps time running, markers
// wait for delivery, pacing never runs ahead of the real-time factor.  Also
// the node's parameter table (io/node_params.h) against its README rows.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <fstream>
#include <future>
#include <mutex>
#include <sstream>
#include <thread>
#include <tuple>
#include <vector>

#include "granular_drag/core/rig.h"
#include "granular_drag/core/scene.h"
#include "granular_drag/io/node_params.h"
#include "test_util.h"

using namespace granular_drag;

namespace {

struct Recorder : RigOutput {
  std::mutex mu;
  std::vector<double> intruder_t, clock_t;
  std::vector<double> clock_before_intruder;  // for each intruder sample, the latest clock time before it
  int stress_n = 0, marker_n = 0, flushes = 0;
  std::vector<std::pair<RigLog, std::string>> logs;
  void intruder(const IntruderSample& s) override {
    std::lock_guard<std::mutex> lk(mu);
    intruder_t.push_back(s.time);
    clock_before_intruder.push_back(clock_t.empty() ? -1e300 : clock_t.back());
  }
  void stress(const StressWindow&) override {
    std::lock_guard<std::mutex> lk(mu);
    ++stress_n;
  }
  void clock(double t) override {
    std::lock_guard<std::mutex> lk(mu);
    clock_t.push_back(t);
  }
  void markers(const Engine&, bool) override {
    std::lock_guard<std::mutex> lk(mu);
    ++marker_n;
  }
  void flush(double, bool) override {
    std::lock_guard<std::mutex> lk(mu);
    ++flushes;
  }
  void log(RigLog level, const std::string& text) override {
    std::lock_guard<std::mutex> lk(mu);
    logs.emplace_back(level, text);
  }
  bool logged(RigLog level, const std::string& part) {
    std::lock_guard<std::mutex> lk(mu);
    for (const auto& l : logs)
      if (l.first == level && l.second.find(part) != std::string::npos) return true;
    return false;
  }
};

std::unique_ptr<Engine> smallBed() {
  Scene sc;
  sc.grains.n = 200;
  sc.drag_force = 0.0;
  return std::make_unique<Engine>(sc);
}

OutputRates everyStep(double dt) {
  OutputRates r;
  r.velocity_rate = 1.0 / dt;  // a stop (and a look at the watchdog) after every step
  r.stress_rate = 0;
  return r;
}

RigSettings paused() {
  RigSettings s;
  s.start_paused = true;
  s.real_time_factor = 0;
  return s;
}

}  // namespace

TEST(Rig, CommandReachesTheEngineAtTheNextStepBoundary) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigController rig(std::move(e), everyStep(dt), paused(), out);
  rig.start();
  EXPECT_TRUE(rig.command(DriveMode::Velocity, 0.25));
  EXPECT_TRUE(rig.command(DriveMode::Force, 0.0625));  // the latest wins
  ASSERT_TRUE(rig.step(1).ok);
  RigStats st = rig.stats();
  EXPECT_EQ(st.mode, "force");
  EXPECT_DOUBLE_EQ(st.command, 0.0625);
  EXPECT_TRUE(rig.command(DriveMode::Velocity, 0.25));
  ASSERT_TRUE(rig.step(1).ok);
  st = rig.stats();
  EXPECT_EQ(st.mode, "velocity");
  EXPECT_DOUBLE_EQ(st.command, 0.25);
  EXPECT_EQ(st.commands_accepted, 3u);
  EXPECT_EQ(st.commands_rejected, 0u);
}

TEST(Rig, InvalidCommandsAreRejectedAndCounted) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s = paused();
  s.max_drag_force = 0.01;
  s.max_drag_velocity = 0.02;  // slow: the health guard's 0.1 d overlap bound holds
  RigController rig(std::move(e), everyStep(dt), s, out);
  rig.start();
  EXPECT_FALSE(rig.command(DriveMode::Force, 0.6));
  EXPECT_FALSE(rig.command(DriveMode::Force, std::nan("")));
  EXPECT_FALSE(rig.command(DriveMode::Velocity, -0.025));
  EXPECT_FALSE(rig.command(DriveMode::Velocity, INFINITY));
  // the bounds are closed (as the scene's ranges, NodeParams.CommandBoundsAreTheScenesRanges):
  // a command at +-limit is accepted, the next double beyond it refused
  EXPECT_TRUE(rig.command(DriveMode::Force, 0.01));
  EXPECT_TRUE(rig.command(DriveMode::Force, -0.01));
  EXPECT_FALSE(rig.command(DriveMode::Force, std::nextafter(0.01, 1.0)));
  EXPECT_TRUE(rig.command(DriveMode::Velocity, -0.02));
  EXPECT_FALSE(rig.command(DriveMode::Velocity, std::nextafter(-0.02, -1.0)));
  EXPECT_TRUE(rig.command(DriveMode::Velocity, 0.015));  // above the force limit: speeds have their own
  const RigReply rep = rig.step(1);
  ASSERT_TRUE(rep.ok) << rep.message;
  const RigStats st = rig.stats();
  EXPECT_EQ(st.commands_rejected, 6u);
  EXPECT_EQ(st.commands_accepted, 4u);
  EXPECT_EQ(st.mode, "velocity");
  EXPECT_DOUBLE_EQ(st.command, 0.015);
}

TEST(Rig, WatchdogDropsTheForceAndReArmsOnTheNextCommand) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s = paused();
  s.command_timeout = 10.5 * dt;
  RigController rig(std::move(e), everyStep(dt), s, out);
  rig.start();
  ASSERT_TRUE(rig.command(DriveMode::Force, 0.0625));
  ASSERT_TRUE(rig.step(10).ok);
  EXPECT_FALSE(rig.stats().watchdog_tripped);  // 10 dt < timeout
  EXPECT_DOUBLE_EQ(rig.stats().command, 0.0625);
  ASSERT_TRUE(rig.step(1).ok);
  RigStats st = rig.stats();
  EXPECT_TRUE(st.watchdog_tripped);
  EXPECT_EQ(st.mode, "force");
  EXPECT_DOUBLE_EQ(st.command, 0.0);
  EXPECT_TRUE(out.logged(RigLog::Warn, "~command_timeout"));
  ASSERT_TRUE(rig.command(DriveMode::Force, 0.03125));
  ASSERT_TRUE(rig.step(1).ok);
  st = rig.stats();
  EXPECT_FALSE(st.watchdog_tripped);
  EXPECT_DOUBLE_EQ(st.command, 0.03125);
  EXPECT_TRUE(out.logged(RigLog::Info, "re-armed"));
}

TEST(Rig, StepRunsExactlyKStepsAndOnlyWhilePaused) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigController rig(std::move(e), everyStep(dt), paused(), out);
  rig.start();
  const uint64_t s0 = rig.stats().step;
  ASSERT_TRUE(rig.step(7).ok);
  EXPECT_EQ(rig.stats().step, s0 + 7);
  EXPECT_EQ(out.intruder_t.size(), 7u);  // every step is a sample here
  EXPECT_FALSE(rig.step(0).ok);
  ASSERT_TRUE(rig.resume().ok);
  const RigReply r = rig.step(1);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("not paused"), std::string::npos);
  const RigReply p = rig.pause();
  EXPECT_TRUE(p.ok);
  EXPECT_NE(p.message.find("paused: true"), std::string::npos);
  const uint64_t s1 = rig.stats().step;
  ASSERT_TRUE(rig.step(3).ok);
  EXPECT_EQ(rig.stats().step, s1 + 3);
}

TEST(Rig, ResetKeepsTimeRunningAndCountsResets) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigController rig(std::move(e), everyStep(dt), paused(), out);
  rig.start();
  ASSERT_TRUE(rig.step(20).ok);
  const double t = rig.stats().sim_time;
  const RigReply r = rig.reset(5);
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_NE(r.message.find("seed: 5"), std::string::npos);
  const RigStats st = rig.stats();
  EXPECT_DOUBLE_EQ(st.sim_time, t);
  EXPECT_EQ(st.resets, 1u);
  EXPECT_TRUE(out.logged(RigLog::Info, "new packing from seed 5"));
  ASSERT_TRUE(rig.step(2).ok);
  EXPECT_NEAR(rig.stats().sim_time, t + 2 * dt, 1e-12);
}

TEST(Rig, ACancelledResetIsRefusedAndTheRigRunsOn) {
  auto stop = std::make_shared<bool>(false);
  auto e = std::make_unique<Engine>(test::cancellableBed(stop, 0.0));
  const double dt = e->dt();
  Recorder out;
  RigController rig(std::move(e), everyStep(dt), paused(), out);
  rig.start();
  ASSERT_TRUE(rig.step(20).ok);
  const RigStats before = rig.stats();
  *stop = true;
  const RigReply r = rig.reset(5);
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("reset cancelled while packing (the bed is unchanged)"), std::string::npos)
      << r.message;
  EXPECT_EQ(rig.stats().resets, 0u);
  EXPECT_EQ(rig.stats().step, before.step);
  ASSERT_TRUE(rig.step(2).ok);
  EXPECT_EQ(rig.stats().step, before.step + 2);
}

// While paused the clock repeats (wall-timed), always at the paused time:
// a subscriber that arrives late sees the current time.  Waits are hang
// guards only (no rate is asserted).
TEST(Rig, PausedRigRepeatsTheClockAtThePausedTime) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s = paused();
  s.paused_clock_period = 0.01;
  RigController rig(std::move(e), everyStep(dt), s, out);
  rig.start();
  ASSERT_TRUE(rig.step(5).ok);
  const double t = rig.stats().sim_time;
  size_t n0 = 0;
  {
    std::lock_guard<std::mutex> lk(out.mu);
    n0 = out.clock_t.size();
  }
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  size_t n = n0;
  while (n < n0 + 3 && std::chrono::steady_clock::now() < end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
    std::lock_guard<std::mutex> lk(out.mu);
    n = out.clock_t.size();
  }
  ASSERT_GE(n, n0 + 3) << "no repeated clock while paused";
  std::lock_guard<std::mutex> lk(out.mu);
  for (size_t k = n0; k < out.clock_t.size(); ++k) EXPECT_EQ(out.clock_t[k], t);
}

// /clock reaches a stop's sim time before the stop's messages go out, also
// where the wall cap thins the ticks and the intruder's rate is not a
// multiple of the clock's: no subscriber is handed a message stamped after
// its own ROS time.  (Before, the sample went out first, one step ahead.)
TEST(Rig, TheClockReachesEveryStampBeforeItsMessage) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s;
  s.real_time_factor = 0;       // as fast as possible
  s.clock_rate = 3.0;           // ticks every 1/3 t0 ...
  s.clock_max_wall_rate = 5.0;  // ... of which the wall cap keeps ~5 a second
  OutputRates r;
  r.velocity_rate = 1.0 / (7 * dt);  // a sample every 7 steps, off the ticks
  r.stress_rate = 0;
  RigController rig(std::move(e), r, s, out);
  rig.start();
  const auto end = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  for (;;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    std::lock_guard<std::mutex> lk(out.mu);
    if (out.intruder_t.size() >= 200 || std::chrono::steady_clock::now() > end) break;
  }
  rig.stop();
  std::lock_guard<std::mutex> lk(out.mu);
  ASSERT_GE(out.intruder_t.size(), 200u);
  for (size_t k = 0; k < out.intruder_t.size(); ++k)
    ASSERT_GE(out.clock_before_intruder[k], out.intruder_t[k]) << "sample " << k;
}

// tune(): new command limits apply to the next command, a new intruder rate
// from the current step on, the real-time factor shows in the stats.
TEST(Rig, TuneChangesLimitsRatesAndTheRealTimeFactor) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  OutputRates r = everyStep(dt);
  r.velocity_rate = 1.0 / (10 * dt);  // a sample every 10 steps
  RigController rig(std::move(e), r, paused(), out);
  rig.start();
  EXPECT_TRUE(rig.command(DriveMode::Force, 0.08));  // the default bound: the scene's 0.1
  EXPECT_FALSE(rig.command(DriveMode::Force, 0.2));
  RigTuning t;
  t.real_time_factor = 7;
  t.max_drag_force = 0.05;
  t.velocity_rate = 1.0 / (5 * dt);  // every 5 steps
  ASSERT_TRUE(rig.tune(t).ok);
  EXPECT_FALSE(rig.command(DriveMode::Force, 0.08));
  EXPECT_TRUE(rig.command(DriveMode::Force, 0.04));
  EXPECT_DOUBLE_EQ(rig.maxDragForce(), 0.05);
  EXPECT_DOUBLE_EQ(rig.stats().real_time_factor, 7.0);
  EXPECT_NEAR(rig.stats().velocity_rate, 1.0 / (5 * dt), 1e-9);
  size_t n0 = 0;
  {
    std::lock_guard<std::mutex> lk(out.mu);
    n0 = out.intruder_t.size();
  }
  ASSERT_TRUE(rig.step(50).ok);
  std::lock_guard<std::mutex> lk(out.mu);
  EXPECT_EQ(out.intruder_t.size() - n0, 10u);  // 50 steps at one sample per 5
}

TEST(Rig, OneMarkerSnapshotInFlightAtATime) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s = paused();
  s.marker_rate = 1.0 / (5 * dt);  // a marker stop every 5 steps
  s.marker_max_wall_rate = 1e3;
  RigController rig(std::move(e), everyStep(dt), s, out);
  rig.start();
  ASSERT_TRUE(rig.step(20).ok);
  EXPECT_EQ(out.marker_n, 0);  // nobody wants markers
  rig.setWants(false, true);
  ASSERT_TRUE(rig.step(20).ok);
  EXPECT_EQ(out.marker_n, 1);  // the first is not delivered yet
  rig.markerDelivered();
  std::this_thread::sleep_for(std::chrono::milliseconds(5));  // past the wall-rate cap
  ASSERT_TRUE(rig.step(5).ok);
  EXPECT_EQ(out.marker_n, 2);
  EXPECT_EQ(rig.stats().marker_snapshots, 2u);
}

TEST(Rig, PacingNeverRunsAheadOfTheRealTimeFactor) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s;
  s.real_time_factor = 2.0;  // 2 t0 per wall second
  RigController rig(std::move(e), everyStep(dt), s, out);
  const auto w0 = std::chrono::steady_clock::now();
  rig.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(rig.pause().ok);
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - w0).count();
  const double sim = rig.stats().sim_time;
  EXPECT_GT(sim, 0.0);
  // an upper bound only (a loaded machine runs slower, never faster), plus one stretch
  EXPECT_LE(sim, 2.0 * wall + 32 * dt);
}

// At a low real-time factor a step is minutes of wall time (rtf 1e-3: one
// step of dt = 0.09 t0 is ~90 s): a request (pause, resume, reset, a tune)
// and a stop are answered out of the pacing wait, not after the 32-step
// stretch it is part of (hours here).  The 60 s are a hang guard only.
TEST(Rig, RequestsAndStopAreAnsweredOutOfThePacingWait) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigSettings s;
  s.real_time_factor = 1e-3;
  RigController rig(std::move(e), everyStep(dt), s, out);
  rig.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(200));  // in the first step's wait by now
  auto answered = [](std::future<RigReply>& f) {
    return f.wait_for(std::chrono::seconds(60)) == std::future_status::ready;
  };
  auto pause = std::async(std::launch::async, [&] { return rig.pause(); });
  ASSERT_TRUE(answered(pause)) << "pause waited for the paced stretch";
  EXPECT_TRUE(pause.get().ok);
  EXPECT_LE(rig.stats().step, 1u);
  auto resume = std::async(std::launch::async, [&] { return rig.resume(); });
  ASSERT_TRUE(answered(resume));
  EXPECT_TRUE(resume.get().ok);
  std::this_thread::sleep_for(std::chrono::milliseconds(200));
  auto reset = std::async(std::launch::async, [&] { return rig.reset(3); });
  ASSERT_TRUE(answered(reset)) << "reset waited for the paced stretch";
  EXPECT_TRUE(reset.get().ok);
  auto stopped = std::async(std::launch::async, [&] {
    rig.stop();
    return RigReply{true, ""};
  });
  ASSERT_TRUE(answered(stopped)) << "stop waited for the paced stretch";
}

// A tiny real-time factor is a slow rig, not a fast one: at 1e-12 the wall
// time a step is due (1e11 s away) overflowed the clock's nanoseconds and
// the wait ended at once, so the rig ran as fast as it could (17423 t0 in 3
// wall s, measured).  A load can only slow the rig, so the bound cannot flake.
TEST(Rig, ATinyRealTimeFactorWaitsInsteadOfRacing) {
  for (const double rtf : {1e-12, 1e-300}) {
    auto e = smallBed();
    Recorder out;
    RigSettings s;
    s.real_time_factor = rtf;
    const double dt = e->dt();
    RigController rig(std::move(e), everyStep(dt), s, out);
    rig.start();
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    EXPECT_LE(rig.stats().step, 1u) << "rtf " << rtf;
    rig.stop();
  }
}

TEST(Rig, StressWindowsOnlyWhileWanted) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  OutputRates r;
  r.velocity_rate = 0;
  r.stress_rate = 1.0 / (10 * dt);
  r.stress_sample_rate = 1.0 / (5 * dt);
  RigController rig(std::move(e), r, paused(), out);
  rig.start();
  ASSERT_TRUE(rig.step(30).ok);
  EXPECT_EQ(out.stress_n, 0);
  EXPECT_EQ(rig.stats().stress_snapshots, 0u);
  rig.setWants(true, false);
  ASSERT_TRUE(rig.step(30).ok);
  EXPECT_EQ(out.stress_n, 3);
  EXPECT_EQ(rig.stats().stress_snapshots, 6u);
  EXPECT_EQ(rig.stats().stress_messages, 3u);
}

TEST(Rig, HealthStopPausesTheRigUntilReset) {
  Scene sc;
  sc.grains.n = 200;
  sc.health.max_overlap = 2e-4;  // just above the packing's largest overlap
  auto e = std::make_unique<Engine>(sc);
  State& s = e->mutableState();
  for (int i = 1; i < s.mobileEnd(); ++i) s.vx[i] = i % 2 ? 2.0 : -2.0;  // grains rammed into each other
  e->rebuildAfterEdit();
  const double dt = e->dt();
  Recorder out;
  RigController rig(std::move(e), everyStep(dt), paused(), out);
  rig.start();
  const RigReply r = rig.step(50);  // stopped on the way: not a success
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("health guard"), std::string::npos) << r.message;
  RigStats st = rig.stats();
  EXPECT_FALSE(st.health_error.empty());
  EXPECT_LT(st.step, 50u);  // stopped on the failing step
  EXPECT_TRUE(st.paused);
  EXPECT_TRUE(out.logged(RigLog::Error, "the rig is paused"));
  const RigReply again = rig.step(1);  // refused, saying why
  EXPECT_FALSE(again.ok);
  EXPECT_NE(again.message.find("health guard stopped the rig"), std::string::npos) << again.message;
  EXPECT_EQ(rig.stats().step, st.step);
  const RigReply run = rig.resume();  // refused too: it would stop again on the same step
  EXPECT_FALSE(run.ok);
  EXPECT_NE(run.message.find("health guard stopped the rig"), std::string::npos) << run.message;
  EXPECT_NE(run.message.find("call reset"), std::string::npos) << run.message;
  EXPECT_TRUE(rig.stats().paused);
  EXPECT_EQ(rig.stats().step, st.step);
  ASSERT_TRUE(rig.reset(2).ok);
  EXPECT_TRUE(rig.stats().health_error.empty());
}

TEST(Rig, CallRunsOnTheSimThreadBetweenSteps) {
  auto e = smallBed();
  const double dt = e->dt();
  Recorder out;
  RigController rig(std::move(e), everyStep(dt), paused(), out);
  rig.start();
  ASSERT_TRUE(rig.step(4).ok);
  const RigReply r = rig.call([](const Engine& en) {
    return RigReply{true, std::to_string(en.stepCount())};
  });
  EXPECT_TRUE(r.ok);
  EXPECT_EQ(r.message, "4");
  rig.stop();
  EXPECT_FALSE(rig.pause().ok);  // stopped: requests are answered, not hung
}

// ---------------------------------------------------------------- the node's parameter table
TEST(NodeParams, DefaultsAreValidAndRangesAreChecked) {
  NodeParams p;
  EXPECT_EQ(validateNodeParams(p), "");
  p.clock_max_wall_rate = -1;
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~clock_max_wall_rate = -1: valid (0, 1e6]");
  p = NodeParams{};
  p.marker_max_wall_rate = 0;
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~marker_max_wall_rate = 0: valid (0, 1e3]");
  p = NodeParams{};
  p.real_time_factor = 0;  // 0 is allowed on its own
  EXPECT_EQ(validateNodeParams(p), "");
  p.command_timeout = INFINITY;
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~command_timeout = inf: valid 0 or > 0");
  p = NodeParams{};
  p.marker_color = "rainbow";
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~marker_color = 'rainbow': valid speed, pressure");
  p = NodeParams{};
  p.publish_queue = 9;
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~publish_queue = 9: valid >= 10");
  p = NodeParams{};
  p.max_drag_force = 10.5;
  EXPECT_NE(validateNodeParams(p).find("~max_drag_force = 10.5"), std::string::npos);
  p.max_drag_force = 0.2;  // above the scene's drag_force range
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~max_drag_force = 0.2: valid (0, 0.1]");
  p = NodeParams{};
  p.diagnostic_period = 1e-6;  // a timer that takes a core
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~diagnostic_period = 1e-06: valid [0.01, 1e6]");
  p.diagnostic_period = 3e9;  // beyond a ROS duration's 2^31 s: it had aborted the node
  EXPECT_EQ(validateNodeParams(p), "invalid parameter ~diagnostic_period = 3e+09: valid [0.01, 1e6]");
  p.diagnostic_period = 0.01;
  EXPECT_EQ(validateNodeParams(p), "");
}

// The node's command bounds are the scene's own ranges: a command the node
// accepts is one a scene file could hold (drag_force [-0.1, 0.1], the health
// guard's bound; drive.velocity [-10, 10]), and so are their defaults.
TEST(NodeParams, CommandBoundsAreTheScenesRanges) {
  const NodeParams defaults;
  const RigSettings rig_defaults;
  const RigTuning tuning_defaults;
  for (const auto& [node, scene, value, rig, tuned] :
       {std::make_tuple("max_drag_force", "drag_force", defaults.max_drag_force, rig_defaults.max_drag_force,
                        tuning_defaults.max_drag_force),
        std::make_tuple("max_drag_velocity", "drive.velocity", defaults.max_drag_velocity,
                        rig_defaults.max_drag_velocity, tuning_defaults.max_drag_velocity)}) {
    const NodeParam* k = findNodeParam(node);
    const SceneParam* sp = findSceneParam(scene);
    ASSERT_TRUE(k && sp) << node;
    const ParamRange& r = sp->spec.range;
    ASSERT_EQ(r.kind, ParamRange::Interval) << scene;
    ASSERT_FALSE(r.hi.of || r.lo.of) << scene;
    EXPECT_EQ(r.lo.value, -r.hi.value) << scene;
    EXPECT_EQ(k->hi, r.hi.value) << node << " is not " << scene << "'s range";
    EXPECT_FALSE(k->hi_open);
    EXPECT_EQ(value, r.hi.value) << node << "'s default";
    EXPECT_EQ(rig, r.hi.value) << "RigSettings' " << node;
    EXPECT_EQ(tuned, r.hi.value) << "RigTuning's " << node;
  }
}

TEST(NodeParams, ReadmeRowsAreTheTable) {
  std::ifstream f(std::string(GD_SOURCE_DIR) + "/README.md");
  ASSERT_TRUE(f) << "README.md not found";
  std::vector<std::string> readme;
  for (std::string line; std::getline(f, line);)
    if (line.rfind("| `~", 0) == 0 && line.rfind("| `~scene/", 0) != 0) readme.push_back(line);
  std::vector<std::string> table;
  std::istringstream rows(nodeParamMarkdown());
  for (std::string line; std::getline(rows, line);) table.push_back(line);
  EXPECT_EQ(readme, table)
      << "README's node parameter rows differ from io/node_params.cpp; the table gives:\n"
      << nodeParamMarkdown();
}

TEST(NodeParams, UnknownPrivateParametersAreNamedWithWhatWasMeant) {
  const std::vector<std::string> shell = {"scene", "dt", "box"};
  EXPECT_TRUE(isNodeParamName("real_time_factor", shell));
  EXPECT_TRUE(isNodeParamName("scene/grains/n", shell));
  EXPECT_TRUE(isNodeParamName("box/Lx", shell));
  EXPECT_FALSE(isNodeParamName("drag_force", shell));
  EXPECT_FALSE(isNodeParamName("real_time_factr", shell));
  EXPECT_FALSE(isNodeParamName("sceneX/phi", shell));
  // a scene key at the top level: where it belongs
  EXPECT_EQ(ignoredParamWarning("drag_force"),
            "unknown parameter ~drag_force ignored: scene keys go under ~scene/, as ~scene/drag_force "
            "(README, \"The ROS rig\")");
  EXPECT_NE(ignoredParamWarning("grains/n").find("as ~scene/grains/n"), std::string::npos);
  // a near miss of a node parameter, and a name too far from any
  EXPECT_NE(ignoredParamWarning("real_time_factr").find("did you mean ~real_time_factor?"),
            std::string::npos);
  EXPECT_NE(ignoredParamWarning("syncmode").find("did you mean ~sync_mode?"), std::string::npos);
  const std::string far = ignoredParamWarning("colour");
  EXPECT_EQ(far.find("did you mean"), std::string::npos) << far;
  EXPECT_NE(far.find("unknown parameter ~colour ignored"), std::string::npos) << far;
}
