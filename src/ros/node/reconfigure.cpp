// See reconfigure.h.
#include "reconfigure.h"

#include <ros/console.h>

#include <cstdio>

namespace granular_drag {

namespace {
std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}
}  // namespace

void RigReconfigure::start(ros::NodeHandle& pnh, RigController& rig, const NodeParams& p,
                           const SceneFile& scene, double velocity_rate) {
  rig_ = &rig;
  p_ = p;
  sf_ = scene;
  velocity_rate_ = velocity_rate;
  // The server starts from the parameter server's values: put the ones in
  // force there first (velocity_rate: the rate the rig runs at, which in
  // sync mode is 1/~sync_period, not the scene's).
  pnh.setParam("real_time_factor", p.real_time_factor);
  pnh.setParam("marker_rate", p.marker_rate);
  pnh.setParam("marker_max_wall_rate", p.marker_max_wall_rate);
  pnh.setParam("marker_color", p.marker_color);
  pnh.setParam("stress_marker_component", p.stress_marker_component);
  pnh.setParam("max_drag_force", p.max_drag_force);
  pnh.setParam("max_drag_velocity", p.max_drag_velocity);
  // ~velocity_rate is only the live copy of output.velocity_rate: one set
  // before the start was replaced without a word
  double given = 0;
  if (pnh.getParam("velocity_rate", given) && given != velocity_rate_)
    ROS_WARN(
        "~velocity_rate = %g set before the start is replaced by the rate in force, %g: at start-up the "
        "rate is the scene's output.velocity_rate (~scene/output/velocity_rate); ~velocity_rate changes it "
        "at run time (dynparam)",
        given, velocity_rate_);
  pnh.setParam("velocity_rate", velocity_rate_);
  server_ = std::make_unique<dynamic_reconfigure::Server<RigConfig>>(server_mu_, pnh);
  server_->setCallback([this](RigConfig& c, uint32_t level) { onChange(c, level); });
}

std::vector<std::string> RigReconfigure::paramNames() {
  std::vector<std::string> out;
  for (const auto& d : RigConfig::__getParamDescriptions__()) out.push_back(d->name);
  return out;
}

std::string RigReconfigure::stressComponent() const {
  std::lock_guard<std::mutex> lk(mu_);
  return p_.stress_marker_component;
}

void RigReconfigure::onChange(RigConfig& c, uint32_t) {
  NodeParams q;
  {
    std::lock_guard<std::mutex> lk(mu_);
    q = p_;
  }
  std::string changes;
  // One key: the table's check on the new value; refused -> the old value back.
  auto number = [&](const char* name, double NodeParams::*field, double& value) {
    if (value == q.*field) return;
    NodeParams t = q;
    t.*field = value;
    const std::string err = checkNodeParam(*findNodeParam(name), t);
    if (!err.empty()) {
      ROS_WARN("dynamic_reconfigure: %s; keeping %s = %s", err.c_str(), name, num(q.*field).c_str());
      value = q.*field;
      return;
    }
    changes += std::string(changes.empty() ? "" : ", ") + name + " " + num(q.*field) + " -> " + num(value);
    q.*field = value;
  };
  auto text = [&](const char* name, std::string NodeParams::*field, std::string& value) {
    if (value == q.*field) return;
    NodeParams t = q;
    t.*field = value;
    const std::string err = checkNodeParam(*findNodeParam(name), t);
    if (!err.empty()) {
      ROS_WARN("dynamic_reconfigure: %s; keeping %s = %s", err.c_str(), name, (q.*field).c_str());
      value = q.*field;
      return;
    }
    changes += std::string(changes.empty() ? "" : ", ") + name + " " + q.*field + " -> " + value;
    q.*field = value;
  };
  number("real_time_factor", &NodeParams::real_time_factor, c.real_time_factor);
  number("marker_rate", &NodeParams::marker_rate, c.marker_rate);
  number("marker_max_wall_rate", &NodeParams::marker_max_wall_rate, c.marker_max_wall_rate);
  text("marker_color", &NodeParams::marker_color, c.marker_color);
  text("stress_marker_component", &NodeParams::stress_marker_component, c.stress_marker_component);
  number("max_drag_force", &NodeParams::max_drag_force, c.max_drag_force);
  number("max_drag_velocity", &NodeParams::max_drag_velocity, c.max_drag_velocity);
  double vrate = velocity_rate_;
  if (c.velocity_rate != velocity_rate_) {
    SceneFile t = sf_;
    t.run.velocity_rate = c.velocity_rate;
    try {
      validateSceneFile(t);  // the key's range and at most one per step
      changes += std::string(changes.empty() ? "" : ", ") + "velocity_rate " + num(velocity_rate_) + " -> " +
                 num(c.velocity_rate);
      vrate = c.velocity_rate;
    } catch (const SceneError& e) {
      ROS_WARN("dynamic_reconfigure: invalid parameter ~velocity_rate (output.velocity_rate): %s; keeping %s",
               e.what(), num(velocity_rate_).c_str());
      c.velocity_rate = velocity_rate_;
    }
  }
  if (changes.empty()) return;
  RigTuning tu;
  tu.real_time_factor = q.real_time_factor;
  tu.max_drag_force = q.max_drag_force;
  tu.max_drag_velocity = q.max_drag_velocity;
  tu.marker_rate = q.marker_rate;
  tu.marker_max_wall_rate = q.marker_max_wall_rate;
  tu.marker_contacts = q.marker_color == "pressure";
  tu.velocity_rate = vrate;
  const RigReply r = rig_->tune(tu);
  if (!r.ok) {
    ROS_WARN("dynamic_reconfigure: not applied (%s)", r.message.c_str());
    return;
  }
  {
    std::lock_guard<std::mutex> lk(mu_);
    p_ = q;
    velocity_rate_ = vrate;
  }
  ROS_INFO("dynamic_reconfigure: %s", changes.c_str());
}

}  // namespace granular_drag
