// granular_drag_node: the simulated drag rig (README, "The node"; drag_node.h for its parts).
#include <ros/ros.h>

#include <csignal>
#include <cstdio>

#include "drag_node.h"

int main(int argc, char** argv) {
  // rosconsole writes INFO to stdout: line-buffered, its lines reach a pipe
  // (roslaunch ... | tee, a CI log) as they happen, not at exit
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  ros::init(argc, argv, "granular_drag_node");
  // SIGTERM (kill, systemd, docker stop, timeout) as Ctrl-C: roscpp's own
  // SIGINT handler only asks for a shutdown, and so does this one, so the
  // node unregisters from the master and stops between two steps instead
  // of dying with its registrations left behind.
  std::signal(SIGTERM, [](int) { ros::requestShutdown(); });
  ros::NodeHandle nh, pnh("~");
  granular_drag::DragNode node(nh, pnh);
  // false: a ROS_FATAL named the bad parameter, or a shutdown stopped the packing
  if (!node.init()) return ros::ok() ? 1 : 0;
  ros::AsyncSpinner spinner(2);
  spinner.start();
  node.start();
  ros::waitForShutdown();
  spinner.stop();
  node.shutdown();
  return granular_drag::GraphWatch::masterLost() ? 2 : 0;  // 2: the master was restarted (graph_watch.h)
}
