// granular_drag_node: the simulated drag rig (README, "The node"; drag_node.h for its parts).
#include <ros/ros.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "drag_node.h"
#include "stop_request.h"

int main(int argc, char** argv) {
  // rosconsole writes INFO to stdout: line-buffered, its lines reach a pipe
  // (roslaunch ... | tee, a CI log) as they happen, not at exit
  std::setvbuf(stdout, nullptr, _IOLBF, 0);
  // SIGINT and SIGTERM are the node's own (stop_request.h): the rig stops
  // and answers what is pending before ROS goes down, then the node
  // unregisters from the master instead of dying with its registrations
  ros::init(argc, argv, "granular_drag_node", ros::init_options::NoSigintHandler);
  granular_drag::installStopHandlers();
  ros::NodeHandle nh, pnh("~");
  granular_drag::DragNode node(nh, pnh);
  // false: a ROS_FATAL named the bad parameter, or a stop ended the packing
  if (!node.init()) {
    const bool stopped = granular_drag::stopRequested();
    ros::shutdown();
    return stopped ? 0 : 1;
  }
  ros::AsyncSpinner spinner(2);
  spinner.start();
  node.start();
  while (!granular_drag::stopRequested()) std::this_thread::sleep_for(std::chrono::milliseconds(20));
  node.shutdown();  // replies to pending calls and goals go out while ROS is up
  spinner.stop();
  ros::shutdown();
  return granular_drag::GraphWatch::masterLost() ? 2 : 0;  // 2: the master was restarted (graph_watch.h)
}
