// drive.schedule: parsing, evaluation, and the engine following it.
#include <gtest/gtest.h>

#include <string>

#include "granular_drag/core/drive_schedule.h"
#include "granular_drag/core/engine.h"
#include "granular_drag/io/summary.h"
#include "test_util.h"

using namespace granular_drag;

namespace {
std::string errorOf(const std::string& text) {
  try {
    parseDriveSchedule(text, false, 0.0);
  } catch (const SceneError& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST(DriveSchedule, ParsesKnotsAndEvaluatesBothShapes) {
  const DriveSchedule st = parseDriveSchedule(" 10:0.05,20 : 0.02 ", false, 0.01);
  ASSERT_EQ(st.knots.size(), 2u);
  EXPECT_EQ(st.forceAt(0), 0.01);  // before the first knot: drag_force
  EXPECT_EQ(st.forceAt(10), 0.05);
  EXPECT_EQ(st.forceAt(19.999), 0.05);
  EXPECT_EQ(st.forceAt(20), 0.02);
  EXPECT_EQ(st.forceAt(1e9), 0.02);
  EXPECT_EQ(st.segmentAt(5), -1);
  EXPECT_EQ(st.segmentAt(15), 0);
  const DriveSchedule li = parseDriveSchedule("10:0.05, 20:0.02", true, 0.01);
  EXPECT_DOUBLE_EQ(li.forceAt(5), 0.03);  // from drag_force at t = 0
  EXPECT_DOUBLE_EQ(li.forceAt(15), 0.035);
  EXPECT_EQ(li.forceAt(25), 0.02);
  const DriveSchedule ramp = parseDriveSchedule("0:0, 100:0.04", true, 0.5);
  EXPECT_DOUBLE_EQ(ramp.forceAt(25), 0.01);  // a knot at t = 0 replaces drag_force
  EXPECT_TRUE(parseDriveSchedule("  ", false, 0.0).empty());
  // a YAML block scalar (`schedule: |`) keeps its line breaks and ends in one
  const DriveSchedule block = parseDriveSchedule("0:0.01,\n10:0.02,\r\n20:0.03\n", false, 0.0);
  ASSERT_EQ(block.knots.size(), 3u);
  EXPECT_EQ(block.forceAt(15), 0.02);
  EXPECT_EQ(block.forceAt(25), 0.03);
}

TEST(DriveSchedule, RefusesBadTextNamingWhy) {
  EXPECT_NE(errorOf("10 0.05").find("has no ':'"), std::string::npos);
  EXPECT_NE(errorOf("10:0.05,,20:0").find("empty entry"), std::string::npos);
  EXPECT_NE(errorOf("10:0.05, 5:0").find("do not increase"), std::string::npos);
  EXPECT_NE(errorOf("-1:0.05").find("negative time"), std::string::npos);
  EXPECT_NE(errorOf("1:nan").find("not a finite number"), std::string::npos);
  EXPECT_NE(errorOf("1:1e999").find("not a finite number"), std::string::npos);
  EXPECT_NE(errorOf("x:1").find("the time 'x'"), std::string::npos);
  std::string many;
  for (int i = 0; i <= kMaxScheduleKnots; ++i) many += std::to_string(i) + ":0,";
  many.pop_back();
  EXPECT_NE(errorOf(many).find("more than 1000 knots"), std::string::npos);
  for (const char* t : {"10 0.05", "-1:0"}) EXPECT_EQ(errorOf(t).rfind("drive.schedule = '", 0), 0u) << t;
}

TEST(DriveSchedule, SceneChecksForcesAndMode) {
  Scene sc;
  sc.drive.schedule = "0:0.05, 10:0.5";
  try {
    sc.validate();
    FAIL();
  } catch (const SceneError& e) {
    EXPECT_NE(std::string(e.what()).find("the force at t = 10"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("drag_force = 0.5 is out of range"), std::string::npos) << e.what();
  }
  sc.drive.schedule = "0:0.05";
  sc.drive.mode = DriveMode::Velocity;
  EXPECT_THROW(sc.validate(), SceneError);
  sc.drive.mode = DriveMode::Force;
  EXPECT_NO_THROW(sc.validate());
}

// The engine applies the schedule's force from the step whose force time
// reaches a knot; a drive command ends the schedule.
TEST(DriveSchedule, EngineFollowsTheScheduleUntilACommand) {
  Scene sc = test::tinyScene(2);
  sc.drive.mode = DriveMode::Force;
  sc.drag_force = 0.001;
  sc.drive.schedule = "1:0.002, 2:0.003";
  Engine e(sc);
  EXPECT_TRUE(e.scheduleActive());
  EXPECT_EQ(e.dragForce(), 0.001);
  while (e.time() + e.dt() < 1.0) {
    e.step(1);
    EXPECT_EQ(e.dragForce(), 0.001) << e.time();
  }
  e.step(1);  // its force time reaches t = 1
  EXPECT_EQ(e.dragForce(), 0.002);
  // the applied force is what the intruder feels: fx[0] holds it plus contacts (none here)
  EXPECT_DOUBLE_EQ(e.state().fx[0], 0.002);
  while (e.time() < 2.5) e.step(1);
  EXPECT_EQ(e.dragForce(), 0.003);
  e.command(DriveMode::Force, 0.004);
  EXPECT_FALSE(e.scheduleActive());
  e.step(10);
  EXPECT_EQ(e.dragForce(), 0.004);
}

TEST(DriveSchedule, SegmentsFromSamples) {
  const DriveSchedule st = parseDriveSchedule("0:0.06, 10:0.02", false, 0.0);
  std::vector<double> t, x, v;
  for (int i = 0; i < 20; ++i) {
    t.push_back(i);
    v.push_back(i < 10 ? 0.5 : 0.0);
    x.push_back(i < 10 ? 0.5 * i : 4.5);
  }
  const auto g = scheduleSegments(st, 20.0, t, x, v, 1.0);
  ASSERT_EQ(g.size(), 2u);
  EXPECT_EQ(g[0].t_start, 0);
  EXPECT_EQ(g[0].t_end, 10);
  EXPECT_EQ(g[0].force_start, 0.06);
  EXPECT_EQ(g[0].samples, 10u);
  EXPECT_EQ(g[0].t_move, 2);  // x = 1 reached at t = 2
  EXPECT_EQ(g[0].force_move, 0.06);
  EXPECT_DOUBLE_EQ(g[0].late_speed, 0.5);
  EXPECT_EQ(g[1].force_start, 0.02);
  EXPECT_EQ(g[1].late_speed, 0.0);
  EXPECT_TRUE(std::isnan(g[1].t_move));  // it stopped
  EXPECT_EQ(g[1].x_end, 4.5);
  const std::string j = scheduleSegmentsJson(g);
  EXPECT_NE(j.find("\"t_move\": null"), std::string::npos) << j;
}

TEST(Summary, LastHalfSpeedIsTheSecondHalfsDisplacementOverItsTime) {
  // x = 0 until t = 4, then 0.5 per unit time: the second half (t >= 5) moves 2.5 in 5
  std::vector<double> t, x;
  for (int i = 0; i <= 10; ++i) {
    t.push_back(i);
    x.push_back(i <= 4 ? 0.0 : 0.5 * (i - 4));
  }
  EXPECT_DOUBLE_EQ(lastHalfSpeed(t, x), 0.5);
  EXPECT_TRUE(std::isnan(lastHalfSpeed({1.0}, {2.0})));
}
