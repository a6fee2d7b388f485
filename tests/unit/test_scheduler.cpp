// The run loop's schedule (core/scheduler.h): every stream falls on the
// steps its rate gives, extra stops trim the stretches without moving them,
// contacts are recorded only where a wanted snapshot falls, windows report
// what they averaged, and a restart after a reset starts the streams afresh.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/scheduler.h"

using namespace granular_drag;

namespace {

Scene smallBed() {
  Scene sc;
  sc.grains.n = 200;
  sc.drag_force = 0.05;
  return sc;
}

// The step of the k-th event of a stream at `rate`: the first at or after k/rate.
uint64_t eventStep(uint64_t k, double rate, double dt) {
  return static_cast<uint64_t>(std::ceil(static_cast<double>(k) / rate / dt - 1e-9));
}

OutputRates noStress(double velocity_rate) {
  OutputRates r;
  r.velocity_rate = velocity_rate;
  r.stress_rate = 0;
  return r;
}

}  // namespace

TEST(Scheduler, IntruderSamplesFallOnTheFirstStepAtOrAfterEachTick) {
  Engine e(smallBed());
  const double rate = 1.0 / (7.3 * e.dt());  // 7.3 steps apart: not a whole number
  Scheduler sch(e, noStress(rate));
  std::vector<uint64_t> at;
  while (e.stepCount() < 200) {
    const StopEvents ev = sch.advance(e, Wants{});
    if (ev.intruder) {
      at.push_back(e.stepCount());
      EXPECT_DOUBLE_EQ(sch.intruderSample().time, e.time());
      EXPECT_DOUBLE_EQ(sch.intruderSample().state.vx, e.intruder().vx);
    }
    EXPECT_FALSE(ev.stress);
    EXPECT_FALSE(ev.contacts);  // nothing wants contacts
  }
  ASSERT_GE(at.size(), 20u);
  for (size_t k = 0; k < at.size(); ++k) EXPECT_EQ(at[k], eventStep(k + 1, rate, e.dt())) << k;
}

TEST(Scheduler, RateFasterThanOneStepGivesOneSamplePerStep) {
  Engine e(smallBed());
  Scheduler sch(e, noStress(3.5 / e.dt()));
  for (int i = 0; i < 25; ++i) {
    const StopEvents ev = sch.advance(e, Wants{});
    EXPECT_EQ(ev.steps, 1u);
    EXPECT_TRUE(ev.intruder);
  }
  EXPECT_EQ(e.stepCount(), 25u);
}

TEST(Scheduler, NothingScheduledRunsToTheLimit) {
  Engine e(smallBed());
  Scheduler sch(e, noStress(0));
  const StopEvents ev = sch.advance(e, Wants{}, 123);
  EXPECT_EQ(ev.steps, 123u);
  EXPECT_TRUE(ev.limit);
  EXPECT_FALSE(ev.intruder);
  EXPECT_EQ(sch.advance(e, Wants{}, 0).steps, 0u);  // a zero limit steps nothing
  EXPECT_EQ(e.stepCount(), 123u);
}

TEST(Scheduler, StepLimitTrimsAStretchWithoutRecordingContacts) {
  Engine e(smallBed());
  OutputRates r;
  r.velocity_rate = 0;
  r.stress_rate = 1.0 / (50 * e.dt());
  r.stress_sample_rate = r.stress_rate;  // one snapshot per window, at its end
  Scheduler sch(e, r);
  StopEvents ev = sch.advance(e, Wants{}, 20);
  EXPECT_EQ(ev.steps, 20u);
  EXPECT_TRUE(ev.limit);
  EXPECT_FALSE(ev.contacts);  // step 20 is no snapshot
  EXPECT_EQ(sch.stressSnapshots(), 0u);
  ev = sch.advance(e, Wants{});
  EXPECT_EQ(e.stepCount(), eventStep(1, r.stress_rate, e.dt()));
  EXPECT_TRUE(ev.contacts);
  EXPECT_TRUE(ev.stress);
  EXPECT_EQ(sch.stressWindow().samples, 1);
  EXPECT_EQ(sch.stressSnapshots(), 1u);
}

TEST(Scheduler, CheckpointStopsCountFromTheStartAndDoNotMoveOtherStreams) {
  Engine e(smallBed());
  e.step(3);  // the run starts off any multiple
  const double rate = 1.0 / (5.5 * e.dt());
  Scheduler sch(e, noStress(rate), ExtraStops{0, 0, 7});
  std::vector<uint64_t> ckpt, samples;
  while (e.stepCount() < 3 + 70) {
    const StopEvents ev = sch.advance(e, Wants{});
    if (ev.checkpoint) ckpt.push_back(e.stepCount());
    if (ev.intruder) samples.push_back(e.stepCount());
    EXPECT_FALSE(ev.contacts);
  }
  ASSERT_EQ(ckpt.size(), 10u);
  for (size_t m = 0; m < ckpt.size(); ++m) EXPECT_EQ(ckpt[m], 3 + 7 * (m + 1));
  // the samples are where they would be without checkpoints
  const uint64_t k0 = static_cast<uint64_t>(std::floor(3 * e.dt() * rate + 1e-9));
  for (size_t m = 0; m < samples.size(); ++m) EXPECT_EQ(samples[m], eventStep(k0 + m + 1, rate, e.dt()));
}

TEST(Scheduler, ClockTicksOnAbsoluteMultiples) {
  Engine e(smallBed());
  e.step(2);
  Scheduler sch(e, noStress(0), ExtraStops{5, 0, 0});
  std::vector<uint64_t> ticks;
  while (e.stepCount() < 40) {
    const StopEvents ev = sch.advance(e, Wants{});
    EXPECT_TRUE(ev.clock);  // the only stream: every stop is a tick
    ticks.push_back(e.stepCount());
  }
  ASSERT_EQ(ticks.size(), 8u);
  for (size_t m = 0; m < ticks.size(); ++m) EXPECT_EQ(ticks[m], 5 * (m + 1));
}

TEST(Scheduler, MarkersTakenOnlyWhenWantedAndRecordContactsOnlyForPressure) {
  Engine e(smallBed());
  Scheduler sch(e, noStress(0), ExtraStops{0, 10, 0});
  StopEvents ev = sch.advance(e, Wants{false, false, false});
  EXPECT_EQ(e.stepCount(), 10u);
  EXPECT_TRUE(ev.marker_due);
  EXPECT_FALSE(ev.marker);
  EXPECT_FALSE(ev.contacts);
  ev = sch.advance(e, Wants{false, true, false});
  EXPECT_EQ(e.stepCount(), 20u);
  EXPECT_TRUE(ev.marker);
  EXPECT_FALSE(ev.contacts);
  ev = sch.advance(e, Wants{false, true, true});
  EXPECT_EQ(e.stepCount(), 30u);
  EXPECT_TRUE(ev.marker);
  EXPECT_TRUE(ev.contacts);
  // a marker not taken does not hold the next one back
  ev = sch.advance(e, Wants{false, false, true});
  EXPECT_EQ(e.stepCount(), 40u);
  EXPECT_FALSE(ev.marker);
  EXPECT_FALSE(ev.contacts);
}

TEST(Scheduler, WindowsAverageEverySnapshotAndCloseOnTime) {
  Engine e(smallBed());
  OutputRates r;
  r.velocity_rate = 0;
  r.stress_rate = 1.0 / (40 * e.dt());
  r.stress_sample_rate = 1.0 / (10 * e.dt());  // 4 snapshots a window, the last closing it
  Scheduler sch(e, r);
  int windows = 0;
  uint64_t snapshots_seen = 0;
  while (e.stepCount() < 120) {
    const StopEvents ev = sch.advance(e, Wants{});
    if (ev.contacts) ++snapshots_seen;
    if (ev.stress) {
      ++windows;
      const StressWindow& w = sch.stressWindow();
      EXPECT_EQ(e.stepCount(), eventStep(windows, r.stress_rate, e.dt()));
      EXPECT_EQ(w.samples, 4);
      EXPECT_EQ(w.surface.samples, 4);
      EXPECT_NEAR(w.length, 40 * e.dt(), 1e-9);
      EXPECT_DOUBLE_EQ(w.time, e.time());
    }
  }
  EXPECT_EQ(windows, 3);
  EXPECT_EQ(snapshots_seen, 12u);
  EXPECT_EQ(sch.stressSnapshots(), 12u);
  EXPECT_EQ(sch.stressWindows(), 3u);
}

TEST(Scheduler, PartialWindowsCoverOnlyTheirSnapshotsAndCountThem) {
  Engine e(smallBed());
  OutputRates r;
  r.velocity_rate = 0;
  r.stress_rate = 1.0 / (40 * e.dt());
  r.stress_sample_rate = 1.0 / (10 * e.dt());
  Scheduler sch(e, r);
  // first window: nobody wants stress -> no snapshot, no contacts, no window
  while (e.stepCount() < 40) {
    const StopEvents ev = sch.advance(e, Wants{false, false, false});
    EXPECT_FALSE(ev.contacts);
    EXPECT_FALSE(ev.stress);
  }
  EXPECT_EQ(sch.stressSnapshots(), 0u);
  // second window: wanted from its third snapshot on
  int stops = 0;
  bool closed = false;
  while (e.stepCount() < 80) {
    const StopEvents ev = sch.advance(e, Wants{++stops > 2, false, false});
    if (ev.stress) {
      closed = true;
      EXPECT_EQ(sch.stressWindow().samples, 2);
      EXPECT_EQ(sch.stressWindow().surface.samples, 2);  // StressGrid.samples == SurfaceStress.samples
      // the snapshots at steps 70 and 80 stand for 60..80: 20 steps, not the window's 40
      EXPECT_NEAR(sch.stressWindow().length, 20 * e.dt(), 1e-9);
    }
  }
  EXPECT_TRUE(closed);
  EXPECT_EQ(sch.stressSnapshots(), 2u);
}

TEST(Scheduler, RestartAfterResetStartsTheStreamsAfresh) {
  Engine e(smallBed());
  OutputRates r;
  r.velocity_rate = 1.0 / (6.5 * e.dt());
  r.stress_rate = 1.0 / (40 * e.dt());
  r.stress_sample_rate = 1.0 / (10 * e.dt());
  Scheduler sch(e, r);
  while (e.stepCount() < 25) sch.advance(e, Wants{}, 25 - e.stepCount());  // into the first window
  e.reset(7);
  sch.restart(e);
  EXPECT_EQ(e.stepCount(), 25u);
  bool closed = false;
  while (!closed) {
    const StopEvents ev = sch.advance(e, Wants{});
    if (ev.stress) {
      closed = true;
      // the first window after the restart holds only snapshots after it
      EXPECT_EQ(e.stepCount(), 40u);
      EXPECT_EQ(sch.stressWindow().samples, 2);  // steps 30 and 40
      EXPECT_NEAR(sch.stressWindow().length, 15 * e.dt(), 1e-9);
    }
  }
  EXPECT_EQ(sch.stressWindows(), 1u);  // the window cut by the reset was dropped, not handed out
}

TEST(Scheduler, RestartPicksUpTheNextTickAfterTheResetStep) {
  Engine e(smallBed());
  const double rate = 1.0 / (6.5 * e.dt());  // ticks at 7, 13, 20, 26, 33, ...
  Scheduler sch(e, noStress(rate), ExtraStops{0, 0, 0});
  sch.advance(e, Wants{}, 22);  // stops at 7
  while (e.stepCount() < 22) sch.advance(e, Wants{}, 22 - e.stepCount());
  e.reset(3);
  sch.restart(e);
  std::vector<uint64_t> at;
  while (at.size() < 3) {
    if (sch.advance(e, Wants{}).intruder) at.push_back(e.stepCount());
  }
  EXPECT_EQ(at, (std::vector<uint64_t>{26, 33, 39}));
}
