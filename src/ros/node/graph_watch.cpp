// See graph_watch.h.
#include "graph_watch.h"

#include <ros/master.h>
#include <ros/this_node.h>

namespace granular_drag {

std::atomic<bool> GraphWatch::lost_{false};

std::vector<std::string> otherPublishers(const std::string& topic, bool& ok) {
  std::vector<std::string> nodes;
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  ok = ros::master::execute("getSystemState", args, result, payload, false);
  if (!ok || payload.getType() != XmlRpc::XmlRpcValue::TypeArray || payload.size() < 1) return nodes;
  XmlRpc::XmlRpcValue& pubs = payload[0];
  for (int i = 0; i < pubs.size(); ++i) {
    if (pubs[i].size() < 2 || static_cast<std::string>(pubs[i][0]) != topic) continue;
    for (int j = 0; j < pubs[i][1].size(); ++j) {
      const std::string n = pubs[i][1][j];
      if (n != ros::this_node::getName()) nodes.push_back(n);
    }
  }
  return nodes;
}

void GraphWatch::start(ros::NodeHandle& nh, bool use_sim_time, bool publish_clock, double period_s) {
  use_sim_time_ = use_sim_time;
  publish_clock_ = publish_clock;
  timer_ = nh.createWallTimer(ros::WallDuration(period_s), &GraphWatch::check, this);
}

void GraphWatch::check(const ros::WallTimerEvent&) {
  if (lost_) return;
  if (!ros::master::check()) {
    if (!master_down_)
      ROS_WARN("the ROS master at %s cannot be reached; the rig keeps running",
               ros::master::getURI().c_str());
    master_down_ = true;
    return;
  }
  // Is this node still known?  A restarted master answers lookupNode with a failure.
  XmlRpc::XmlRpcValue args, result, payload;
  args[0] = ros::this_node::getName();
  args[1] = ros::this_node::getName();
  if (!ros::master::execute("lookupNode", args, result, payload, false)) {
    lost_ = true;
    ROS_FATAL(
        "the ROS master at %s was restarted: it no longer knows this node (%s), its topics, services and "
        "parameters, and roscpp does not register them again. Shutting down (exit status 2); start the "
        "launch "
        "again, which also sets the parameters again (README, \"Master loss\")",
        ros::master::getURI().c_str(), ros::this_node::getName().c_str());
    ros::requestShutdown();
    return;
  }
  if (master_down_) ROS_INFO("the ROS master at %s is reachable again", ros::master::getURI().c_str());
  master_down_ = false;
  if (!use_sim_time_) return;
  bool ok = false;
  const std::vector<std::string> others = otherPublishers("/clock", ok);
  if (ok) checkClock(others);
}

void GraphWatch::checkClock(const std::vector<std::string>& others) {
  std::string who;
  for (const auto& n : others) who += (who.empty() ? "" : ", ") + n;
  if (who == last_clock_report_) return;
  last_clock_report_ = who;
  if (publish_clock_ && !others.empty()) {
    ROS_WARN(
        "another node publishes /clock besides this rig (%s): ROS time will jump back and forth. On one "
        "master "
        "exactly one rig should have ~publish_clock true (multi_rig.launch: publish_clock:=false for the "
        "others)",
        who.c_str());
  } else if (!publish_clock_ && others.empty()) {
    ROS_WARN(
        "~publish_clock is false and no node publishes /clock: ROS time stands still for nodes on sim time");
  } else if (!publish_clock_) {
    ROS_INFO("/clock comes from %s (~publish_clock is false)", who.c_str());
  }
}

}  // namespace granular_drag
