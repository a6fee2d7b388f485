<?xml version="1.0"?>
<package format="2">
  <name>granular_drag</name>
  <version>0.1.0</version>
  <description>
    A simulated granular-drag testbed: a DEM simulation of a disk pulled through a 2D bed of
    bidisperse frictional grains (Takada et al., EPJ Web Conf. 249, 03033, 2021), behind a ROS
    node that publishes the intruder's velocity, load cell, particle markers and stress grids
    and accepts drag commands.
  </description>
  <maintainer email="dev@granular-drag.invalid">granular_drag developers</maintainer>
  <license>BSD-3-Clause</license>

  <buildtool_depend>catkin</buildtool_depend>
  <build_depend>message_generation</build_depend>
  <build_depend>yaml-cpp</build_depend>
  <depend>roscpp</depend>
  <depend>rosbag</depend>
  <depend>roslz4</depend>
  <depend>std_msgs</depend>
  <depend>std_srvs</depend>
  <depend>geometry_msgs</depend>
  <depend>visualization_msgs</depend>
  <depend>diagnostic_msgs</depend>
  <depend>diagnostic_updater</depend>
  <depend>rosgraph_msgs</depend>
  <depend>tf2_ros</depend>
  <depend>actionlib</depend>
  <depend>actionlib_msgs</depend>
  <depend>dynamic_reconfigure</depend>
  <exec_depend>message_runtime</exec_depend>
  <exec_depend>rviz</exec_depend>
  <test_depend>rostest</test_depend>
  <test_depend>gtest</test_depend>
</package>
