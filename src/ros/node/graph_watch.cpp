// See graph_watch.h.
#include "graph_watch.h"

#include <ros/master.h>
#include <ros/this_node.h>
#include <ros/topic_manager.h>

#include <algorithm>

#include "stop_request.h"

namespace granular_drag {

std::atomic<bool> GraphWatch::lost_{false};

namespace {

// The master's getSystemState: [publishers, subscribers, services], each a
// list of [name, [node, ...]] (false when the master did not answer).
bool systemState(XmlRpc::XmlRpcValue& payload) {
  XmlRpc::XmlRpcValue args, result;
  args[0] = ros::this_node::getName();
  return ros::master::execute("getSystemState", args, result, payload, false) &&
         payload.getType() == XmlRpc::XmlRpcValue::TypeArray && payload.size() >= 2;
}

// The nodes of `topic` in the state's list `role` (0 publishers, 1 subscribers).
std::vector<std::string> graphNodes(XmlRpc::XmlRpcValue& state, int role, const std::string& topic) {
  std::vector<std::string> nodes;
  XmlRpc::XmlRpcValue& list = state[role];
  for (int i = 0; i < list.size(); ++i) {
    if (list[i].size() < 2 || static_cast<std::string>(list[i][0]) != topic) continue;
    for (int j = 0; j < list[i][1].size(); ++j) nodes.push_back(list[i][1][j]);
  }
  return nodes;
}

}  // namespace

std::vector<std::string> otherPublishers(const std::string& topic, bool& ok) {
  XmlRpc::XmlRpcValue state;
  ok = systemState(state);
  if (!ok) return {};
  std::vector<std::string> nodes = graphNodes(state, 0, topic);
  nodes.erase(std::remove(nodes.begin(), nodes.end(), ros::this_node::getName()), nodes.end());
  return nodes;
}

std::vector<std::string> unconnectedTopics(const std::vector<std::string>& topics) {
  XmlRpc::XmlRpcValue state;
  if (!systemState(state)) return topics;
  std::vector<std::string> out;
  for (const std::string& t : topics) {
    const size_t listed = graphNodes(state, 1, t).size();
    // roscpp's links to subscribers of this process's publication of t (every
    // publisher in it: the tf broadcaster's and the diagnostics' too)
    const size_t linked = ros::TopicManager::instance()->getNumSubscribers(t);
    if (listed == 0 || linked < listed) out.push_back(t);
  }
  return out;
}

bool waitForSubscribers(const std::vector<std::string>& topics, double timeout_s) {
  if (topics.empty()) return true;
  const auto join = [](const std::vector<std::string>& v) {
    std::string s;
    for (const auto& t : v) s += (s.empty() ? "" : ", ") + t;
    return s;
  };
  ROS_INFO("waiting for the subscribers of %s before the rig starts (~wait_for_subscribers)",
           join(topics).c_str());
  const ros::WallTime t0 = ros::WallTime::now();
  ros::WallTime last_log = t0;
  while (!stopRequested()) {  // Ctrl-C: seen within one poll
    const std::vector<std::string> missing = unconnectedTopics(topics);
    const double waited = (ros::WallTime::now() - t0).toSec();
    if (missing.empty()) {
      ROS_INFO("every subscriber connected after %.2f wall s: the rig starts", waited);
      return true;
    }
    if (waited >= timeout_s) {
      ROS_WARN(
          "after %.0f wall s %s still without a subscriber or with one not connected: the rig starts "
          "anyway, and a recorder of these topics misses what is published before it connects",
          timeout_s, join(missing).c_str());
      return true;
    }
    if ((ros::WallTime::now() - last_log).toSec() >= 5.0) {
      last_log = ros::WallTime::now();
      ROS_INFO("still waiting for the subscribers of %s (%.0f wall s)", join(missing).c_str(), waited);
    }
    ros::WallDuration(0.05).sleep();
  }
  return false;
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
