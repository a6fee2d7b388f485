// Lockstep on the ROS-free rig (core/rig.h, advance): the command is applied
// before the first step and exactly once, k steps exactly, the bound, a health
// stop refuses, a long advance is cancelled by pause / reset / its caller while
// stats() and call() keep answering, and sync mode advances one period per
// command (or per timeout).  Wall-clock only as hang guards.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <mutex>
#include <thread>
#include <vector>

#include "granular_drag/core/rig.h"

using namespace granular_drag;

namespace {

struct Quiet : RigOutput {
  std::mutex mu;
  std::vector<double> intruder_t;
  std::vector<std::string> warns;
  void intruder(const IntruderSample& s) override {
    std::lock_guard<std::mutex> lk(mu);
    intruder_t.push_back(s.time);
  }
  void stress(const StressWindow&) override {}
  void clock(double) override {}
  void markers(const Engine&, bool) override {}
  void flush(double, bool) override {}
  void log(RigLog level, const std::string& text) override {
    std::lock_guard<std::mutex> lk(mu);
    if (level == RigLog::Warn) warns.push_back(text);
  }
  size_t samples() {
    std::lock_guard<std::mutex> lk(mu);
    return intruder_t.size();
  }
};

std::unique_ptr<Engine> bed(int n = 200) {
  Scene sc;
  sc.grains.n = n;
  sc.drag_force = 0.0;
  return std::make_unique<Engine>(sc);
}

RigSettings lockstep(uint64_t max_steps = 0) {
  RigSettings s;
  s.start_paused = true;
  s.real_time_factor = 0;
  s.max_advance_steps = max_steps;
  return s;
}

OutputRates rates(double velocity_rate) {
  OutputRates r;
  r.velocity_rate = velocity_rate;
  r.stress_rate = 0;
  return r;
}

RigCommand force(double f) { return {true, DriveMode::Force, f}; }
RigCommand velocity(double v) { return {true, DriveMode::Velocity, v}; }

double seconds(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

TEST(RigAdvance, CommandBeforeTheFirstStepExactlyOnceAndTheStateAtTheEnd) {
  auto e = bed();
  const double dt = e->dt();
  Quiet out;
  RigController rig(std::move(e), rates(2.0), lockstep(), out);
  rig.start();
  const uint64_t s0 = rig.stats().step;
  // a topic command pending at the boundary: the advance's own command wins
  EXPECT_TRUE(rig.command(DriveMode::Force, 0.03));
  RigAdvanceResult r = rig.advance(5, velocity(0.125));
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_FALSE(r.cancelled);
  EXPECT_EQ(r.steps_done, 5u);
  EXPECT_EQ(r.step, s0 + 5);
  EXPECT_NEAR(r.sim_time, (s0 + 5) * dt, 1e-9);
  EXPECT_EQ(r.mode, "velocity");
  EXPECT_DOUBLE_EQ(r.command, 0.125);
  EXPECT_DOUBLE_EQ(r.intruder.vx, 0.125);  // held from the first step on
  // no command: the drive stays
  r = rig.advance(3, RigCommand{});
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.mode, "velocity");
  EXPECT_EQ(r.step, s0 + 8);
  r = rig.advance(1, {true, DriveMode::Held, 99.0});  // held: the value is ignored
  ASSERT_TRUE(r.ok) << r.message;
  EXPECT_EQ(r.mode, "held");
  EXPECT_DOUBLE_EQ(r.intruder.vx, 0.0);
  for (int i = 0; i < 20; ++i) {
    r = rig.advance(2, force(0.001 * i));
    ASSERT_TRUE(r.ok);
    EXPECT_DOUBLE_EQ(r.command, 0.001 * i);
  }
  const RigStats st = rig.stats();
  EXPECT_EQ(st.advance_commands, 22u);  // one per advance that carried a command
  EXPECT_EQ(st.advances, 23u);
  EXPECT_FALSE(st.advancing);
}

TEST(RigAdvance, BoundsAndBadCommandsAreRefusedNamingTheBound) {
  Quiet out;
  RigController rig(bed(), rates(2.0), lockstep(1000), out);
  rig.start();
  const RigAdvanceResult ran = rig.advance(3, force(0.002));
  ASSERT_TRUE(ran.ok);
  RigAdvanceResult r = rig.advance(1001, RigCommand{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("valid 1 .. 1000 (~max_step_count)"), std::string::npos) << r.message;
  r = rig.advance(0, RigCommand{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("steps = 0 is out of range: valid 1 .. 1000 (~max_step_count)"), std::string::npos)
      << r.message;
  r = rig.advance(1, force(NAN));
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("rejected"), std::string::npos);
  // a refusal carries the state as it is (it used to say time 0, step 0, force 0)
  EXPECT_EQ(r.step, ran.step);
  EXPECT_EQ(r.sim_time, ran.sim_time);
  EXPECT_EQ(r.intruder.x, ran.intruder.x);
  EXPECT_EQ(r.mode, "force");
  EXPECT_EQ(r.command, 0.002);
  EXPECT_EQ(r.steps_done, 0u);
  EXPECT_FALSE(rig.advance(1, velocity(11)).ok);
  ASSERT_TRUE(rig.pause().ok);  // a fresh stats copy
  EXPECT_EQ(rig.stats().step, 3u);
  EXPECT_EQ(rig.stats().commands_rejected, 2u);
  r = rig.advance(2, RigCommand{true, DriveMode::Held, 0.0});  // held: no force in force
  ASSERT_TRUE(r.ok);
  EXPECT_EQ(r.mode, "held");
  EXPECT_EQ(r.command, 0.0);
  ASSERT_TRUE(rig.resume().ok);
  r = rig.advance(1, RigCommand{});
  EXPECT_FALSE(r.ok);
  EXPECT_NE(r.message.find("not paused"), std::string::npos);
}

TEST(RigAdvance, ALongAdvanceIsCancelledByPauseResetOrItsCallerAndBlocksNothing) {
  Quiet out;
  RigController rig(bed(), rates(2.0), lockstep(), out);
  rig.start();
  for (const char* by : {"pause", "reset", "its caller"}) {
    auto handle = std::make_shared<RigAdvanceHandle>();
    auto fut = rig.advanceAsync(1000000000ull, force(0.0), handle);
    // it runs: progress grows, stats() and call() answer meanwhile
    const auto t0 = std::chrono::steady_clock::now();
    while (handle->progress().steps_done < 100) {
      ASSERT_LT(seconds(t0), 60.0) << "hang guard";
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    EXPECT_TRUE(rig.stats().advancing);
    EXPECT_TRUE(rig.call([](const Engine&) { return RigReply{true, "served"}; }).ok);
    const std::string what(by);
    if (what == "pause") {
      EXPECT_TRUE(rig.pause().ok);
    } else if (what == "reset") {
      EXPECT_TRUE(rig.reset(3).ok);
    } else {
      handle->cancel();
    }
    const RigAdvanceResult r = rig.wait(fut);
    EXPECT_FALSE(r.ok);
    EXPECT_TRUE(r.cancelled);
    EXPECT_NE(r.message.find("cancelled by " + what), std::string::npos) << r.message;
    EXPECT_GE(r.steps_done, 100u);
    EXPECT_LT(r.steps_done, 1000000000ull);
    EXPECT_FALSE(rig.stats().advancing);
    EXPECT_TRUE(rig.stats().paused);
  }
  // one at a time
  auto h = std::make_shared<RigAdvanceHandle>();
  auto fut = rig.advanceAsync(1000000000ull, RigCommand{}, h);
  const auto t0 = std::chrono::steady_clock::now();
  while (!rig.stats().advancing) {
    ASSERT_LT(seconds(t0), 60.0) << "hang guard";
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  const RigAdvanceResult second = rig.advance(1, RigCommand{});
  EXPECT_FALSE(second.ok);
  EXPECT_NE(second.message.find("another advance is running"), std::string::npos);
  rig.stop();
  EXPECT_FALSE(rig.wait(fut).ok);  // stopped: answered, not hung
}

TEST(RigAdvance, TopicCommandsDuringAnAdvanceWaitForTheNextBoundary) {
  Quiet out;
  RigController rig(bed(), rates(1000.0), lockstep(), out);
  rig.start();
  auto h = std::make_shared<RigAdvanceHandle>();
  auto fut = rig.advanceAsync(1000000, force(0.0), h);
  const auto t0 = std::chrono::steady_clock::now();
  while (h->progress().steps_done < 10) {
    ASSERT_LT(seconds(t0), 60.0) << "hang guard";
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  }
  rig.command(DriveMode::Velocity, 0.01);  // mid-advance
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  h->cancel();
  const RigAdvanceResult r = rig.wait(fut);
  ASSERT_TRUE(r.cancelled) << r.message;
  EXPECT_EQ(r.mode, "force");  // the period kept its command
  const RigAdvanceResult next = rig.advance(1, RigCommand{});
  EXPECT_EQ(next.mode, "velocity");  // applied at the next boundary
}

TEST(RigAdvance, SyncModeAdvancesOnePeriodPerCommand) {
  auto e = bed();
  const double dt = e->dt();
  Quiet out;
  RigSettings s;
  s.real_time_factor = 0;
  s.sync_mode = true;
  s.sync_timeout = 1000.0;               // never, in this test
  const double rate = 1.0 / (4.5 * dt);  // a period of 4 or 5 steps
  RigController rig(std::move(e), rates(rate), s, out);
  rig.start();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(rig.stats().step, 0u);  // no command yet: no step (nothing lost at connection)
  for (int k = 1; k <= 10; ++k) {
    ASSERT_TRUE(rig.command(DriveMode::Force, 0.001 * k));
    const auto t0 = std::chrono::steady_clock::now();
    while (out.samples() < static_cast<size_t>(k)) {
      ASSERT_LT(seconds(t0), 60.0) << "hang guard";
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    EXPECT_EQ(out.samples(), static_cast<size_t>(k));  // one period, one sample, then it waits
  }
  const RigStats st = rig.stats();
  EXPECT_EQ(st.sync_periods, 10u);
  EXPECT_EQ(st.sync_timeouts, 0u);
  EXPECT_NEAR(out.intruder_t.back(), 10 * 4.5 * dt, 1.01 * dt);
  // paused: no period even with a command
  ASSERT_TRUE(rig.pause().ok);
  EXPECT_DOUBLE_EQ(rig.stats().command, 0.01);  // the last period's command
  rig.command(DriveMode::Force, 0.0);
  std::this_thread::sleep_for(std::chrono::milliseconds(100));
  EXPECT_EQ(out.samples(), 10u);
}

TEST(RigAdvance, SyncModeTimesOutLoggedAndCountedOnlyAfterTheFirstCommand) {
  Quiet out;
  RigSettings s;
  s.real_time_factor = 0;
  s.sync_mode = true;
  s.sync_timeout = 0.05;
  RigController rig(bed(), rates(2.0), s, out);
  rig.start();
  // no timeout before the first command: the rig stands still however long
  // its controller takes to connect
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_EQ(rig.stats().step, 0u);
  EXPECT_EQ(rig.stats().sync_timeouts, 0u);
  ASSERT_TRUE(rig.command(DriveMode::Force, 0.001));  // then silence: a period every ~sync_timeout
  const auto t0 = std::chrono::steady_clock::now();
  while (rig.stats().sync_timeouts < 3) {
    ASSERT_LT(seconds(t0), 60.0) << "hang guard";
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  rig.stop();
  EXPECT_GE(out.samples(), 2u);
  std::lock_guard<std::mutex> lk(out.mu);
  ASSERT_FALSE(out.warns.empty());
  EXPECT_NE(out.warns[0].find("~sync_timeout"), std::string::npos);
}
