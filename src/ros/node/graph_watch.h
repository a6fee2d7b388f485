// GraphWatch: what the node checks on the master every few wall seconds
// (wall timers: sim time may stand still).
//   /clock    with publish_clock, another node publishing /clock is a clash
//             (two rigs' times interleave: ROS time jumps back): a WARN names
//             it, once per change of who publishes.  Without publish_clock,
//             no /clock publisher at all is reported once (ROS time stands
//             still for the nodes on sim time).
//   master    a master that was restarted under the node has forgotten its
//             topics, services and parameters; roscpp does not register them
//             again.  The node notices (lookupNode of its own name fails on a
//             reachable master), logs a FATAL saying so and shuts down with
//             exit status 2 (README, "Master loss").  A master that cannot
//             be reached is a WARN once; the rig keeps simulating meanwhile.
// And once, before the rig starts: with ~wait_for_subscribers, that the
// subscribers of those topics are connected (waitForSubscribers, below).
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <string>
#include <vector>

namespace granular_drag {

class GraphWatch {
 public:
  // use_sim_time: /clock matters; publish_clock: this node publishes it.
  void start(ros::NodeHandle& nh, bool use_sim_time, bool publish_clock, double period_s = 2.0);
  // Set once the master was found restarted (main's exit status).
  static bool masterLost() { return lost_; }

 private:
  void check(const ros::WallTimerEvent&);
  void checkClock(const std::vector<std::string>& others);
  bool use_sim_time_ = false, publish_clock_ = false;
  bool master_down_ = false;
  std::string last_clock_report_ = "-";
  ros::WallTimer timer_;
  static std::atomic<bool> lost_;
};

// The nodes other than this one that publish `topic`, from getSystemState
// (ok false when the master did not answer).
std::vector<std::string> otherPublishers(const std::string& topic, bool& ok);

// Of `topics` (resolved names), those with no subscriber on the master, or
// with fewer connections from this process than subscribers the master lists
// (one registered but not yet connected: what this node publishes now never
// reaches it).  A master that does not answer leaves every topic in.
std::vector<std::string> unconnectedTopics(const std::vector<std::string>& topics);
// Polls unconnectedTopics every 50 ms until it is empty (true), or timeout_s
// wall seconds have passed (true, with a WARN naming the topics), or the
// node shuts down (false); an INFO at the start and every 5 s.
bool waitForSubscribers(const std::vector<std::string>& topics, double timeout_s);

}  // namespace granular_drag
