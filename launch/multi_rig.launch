<?xml version="1.0"?>
<!--
  Two rigs on one master, in the namespaces rig1 and rig2 (README, "Many rigs
  on one master"):

    roslaunch granular_drag multi_rig.launch
    rostopic pub -1 /rig2/drag_force std_msgs/Float64 0.05
    rosservice call /rig1/pause

  Each rig's topics and services are under its namespace (/rig1/intruder/velocity,
  /rig2/step, ...), its tf frames are rig1/bed -> rig1/intruder and rig2/bed ->
  rig2/intruder, its default checkpoint file is rig1.granular_drag.ckpt /
  rig2.granular_drag.ckpt (in ROS_HOME), its bag rig1.bag / rig2.bag, and its
  diagnostics status is named rig1/granular_drag: rig.  Only rig1 publishes
  /clock (clock_rig:=rig2 hands it to rig2): every node on sim time follows
  rig1's time; rig2 stamps its messages with its own sim time.  Give both rigs
  the same real_time_factor for their times to stay close.
-->
<launch>
  <arg name="scene" default="$(find granular_drag)/config/paper_phi080.yaml"/>
  <arg name="scene_overrides" default=""/>
  <arg name="real_time_factor" default=""/>
  <!-- the one rig that publishes /clock: rig1 or rig2 -->
  <arg name="clock_rig" default="rig1"/>
  <!-- clock_rig must name one of the two rigs (any other name left both without /clock): roslaunch
       stops on this line with "invalid literal for int() ... 'clock_rig must be rig1 or rig2, not X'" -->
  <arg name="clock_rig_checked" value="$(eval clock_rig if clock_rig in ('rig1', 'rig2') else int('clock_rig must be rig1 or rig2, not ' + clock_rig))"/>
  <arg name="drag_force1" default=""/>
  <arg name="drag_force2" default=""/>
  <arg name="record" default="false"/>
  <arg name="start_paused" default=""/>

  <group ns="rig1">
    <include file="$(find granular_drag)/launch/drag.launch">
      <arg name="scene" value="$(arg scene)"/>
      <arg name="scene_overrides" value="$(arg scene_overrides)"/>
      <arg name="real_time_factor" value="$(arg real_time_factor)"/>
      <arg name="drag_force" value="$(arg drag_force1)"/>
      <arg name="publish_clock" value="$(eval arg('clock_rig_checked') == 'rig1')"/>
      <arg name="record" value="$(arg record)"/>
      <arg name="bag" value="rig1.bag"/>
      <arg name="start_paused" value="$(arg start_paused)"/>
    </include>
  </group>
  <group ns="rig2">
    <include file="$(find granular_drag)/launch/drag.launch">
      <arg name="scene" value="$(arg scene)"/>
      <arg name="scene_overrides" value="$(arg scene_overrides)"/>
      <arg name="real_time_factor" value="$(arg real_time_factor)"/>
      <arg name="drag_force" value="$(arg drag_force2)"/>
      <arg name="publish_clock" value="$(eval arg('clock_rig_checked') == 'rig2')"/>
      <arg name="record" value="$(arg record)"/>
      <arg name="bag" value="rig2.bag"/>
      <arg name="start_paused" value="$(arg start_paused)"/>
    </include>
  </group>
</launch>
