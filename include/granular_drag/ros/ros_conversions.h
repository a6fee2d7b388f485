// The one place that turns the scheduler's plain results (core/scheduler.h)
// into ROS messages.  The node and the headless bag writer both call these,
// so a bag from either is read by the same analysis.  Every stamp is sim time
// (engine time in t0, as ros::Time seconds).
#pragma once

#include <geometry_msgs/PoseStamped.h>
#include <geometry_msgs/TwistStamped.h>
#include <geometry_msgs/WrenchStamped.h>
#include <ros/time.h>
#include <std_msgs/String.h>

#include <string>

#include "granular_drag/StressGrid.h"
#include "granular_drag/SurfaceStress.h"
#include "granular_drag/core/scheduler.h"

namespace granular_drag {

// Topic names, relative (a rig can live in a namespace), and the frame.
namespace topics {
constexpr const char* kVelocity = "intruder/velocity";    // geometry_msgs/TwistStamped
constexpr const char* kPose = "intruder/pose";            // geometry_msgs/PoseStamped
constexpr const char* kWrench = "intruder/wrench";        // geometry_msgs/WrenchStamped (load cell)
constexpr const char* kStressGrid = "stress_grid";        // granular_drag/StressGrid
constexpr const char* kSurfaceStress = "surface_stress";  // granular_drag/SurfaceStress
constexpr const char* kScene = "scene";                   // std_msgs/String: resolved scene YAML
constexpr const char* kBedFrame = "bed";
constexpr const char* kIntruderFrame = "intruder";
}  // namespace topics

ros::Time simTime(double t);  // t0 -> ros::Time (t0 taken as one second)

geometry_msgs::TwistStamped toTwist(const IntruderSample& s);
geometry_msgs::PoseStamped toPose(const IntruderSample& s);
geometry_msgs::WrenchStamped toWrench(const IntruderSample& s);  // force of the grains on the intruder
StressGrid toStressGrid(const StressWindow& w);
SurfaceStress toSurfaceStress(const StressWindow& w);
std_msgs::String toSceneMsg(const std::string& yaml);

}  // namespace granular_drag
