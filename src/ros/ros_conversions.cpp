#include "granular_drag/ros/ros_conversions.h"

#include <cmath>

namespace granular_drag {

ros::Time simTime(double t) {
  // rosbag refuses stamps below ros::TIME_MIN (1 ns): t = 0 maps to it.
  ros::Time r;
  r.fromSec(std::max(0.0, t));
  if (r < ros::TIME_MIN) r = ros::TIME_MIN;
  return r;
}

namespace {
std_msgs::Header header(double t, const char* frame) {
  std_msgs::Header h;
  h.stamp = simTime(t);
  h.frame_id = frame;
  return h;
}
}  // namespace

geometry_msgs::TwistStamped toTwist(const IntruderSample& s) {
  const IntruderState& in = s.state;
  geometry_msgs::TwistStamped m;
  m.header = header(s.time, topics::kBedFrame);
  m.twist.linear.x = in.vx;
  m.twist.linear.y = in.vy;
  m.twist.angular.z = in.w;
  return m;
}

geometry_msgs::PoseStamped toPose(const IntruderSample& s) {
  const IntruderState& in = s.state;
  geometry_msgs::PoseStamped m;
  m.header = header(s.time, topics::kBedFrame);
  // x is unwrapped (distance travelled); wrap with the bed's Lx for display.
  m.pose.position.x = in.x;
  m.pose.position.y = in.y;
  // rotation about z by the intruder's angle (integrated from its spin)
  m.pose.orientation.z = std::sin(0.5 * in.angle);
  m.pose.orientation.w = std::cos(0.5 * in.angle);
  return m;
}

geometry_msgs::WrenchStamped toWrench(const IntruderSample& s) {
  const IntruderState& in = s.state;
  geometry_msgs::WrenchStamped m;
  m.header = header(s.time, topics::kBedFrame);
  m.wrench.force.x = in.fx;
  m.wrench.force.y = in.fy;
  m.wrench.torque.z = in.torque;
  return m;
}

StressGrid toStressGrid(const StressWindow& w) {
  const StressField& f = w.grid;
  StressGrid m;
  m.header = header(w.time, f.spec.intruder_frame ? topics::kIntruderFrame : topics::kBedFrame);
  m.origin_x = f.spec.origin_x;
  m.origin_y = f.spec.origin_y;
  m.cell_size = f.spec.cell;
  m.nx = f.spec.nx;
  m.ny = f.spec.ny;
  m.kernel_width = f.spec.kernel_width;
  m.averaging_window = w.length;
  m.samples = w.samples;  // the snapshots averaged (the averaged field itself counts as 1)
  m.intruder_frame = f.spec.intruder_frame;
  m.contact_xx = f.c_xx;
  m.contact_xy = f.c_xy;
  m.contact_yx = f.c_yx;
  m.contact_yy = f.c_yy;
  m.kinetic_xx = f.k_xx;
  m.kinetic_xy = f.k_xy;
  m.kinetic_yx = f.k_yx;
  m.kinetic_yy = f.k_yy;
  return m;
}

SurfaceStress toSurfaceStress(const StressWindow& w) {
  const SurfaceStressAccumulator& s = w.surface;
  SurfaceStress m;
  m.header = header(w.time, topics::kBedFrame);
  m.intruder_diameter = 2 * s.radius;
  m.averaging_window = w.length;
  m.samples = s.samples;
  m.theta = s.theta();
  m.sigma_rr = s.sigmaRR();
  return m;
}

std_msgs::String toSceneMsg(const std::string& yaml) {
  std_msgs::String m;
  m.data = yaml;
  return m;
}

}  // namespace granular_drag
