// granular_drag_node: the simulated drag rig (README, "The node"; drag_node.h for its parts).
#include <ros/ros.h>

#include "drag_node.h"

int main(int argc, char** argv) {
  ros::init(argc, argv, "granular_drag_node");
  ros::NodeHandle nh, pnh("~");
  granular_drag::DragNode node(nh, pnh);
  if (!node.init()) return 1;  // ROS_FATAL already names the bad parameter
  ros::AsyncSpinner spinner(2);
  spinner.start();
  node.start();
  ros::waitForShutdown();
  spinner.stop();
  node.shutdown();
  return granular_drag::GraphWatch::masterLost() ? 2 : 0;  // 2: the master was restarted (graph_watch.h)
}
