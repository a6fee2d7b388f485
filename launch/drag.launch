<?xml version="1.0"?>
<!--
  The granular drag rig: granular_drag_node with a scene file, optional rviz
  (on screen or headless under a virtual X display), optional rosbag record.

    roslaunch granular_drag drag.launch
    roslaunch granular_drag drag.launch drag_force:=0.05 rviz:=true
    roslaunch granular_drag drag.launch rviz:=true headless:=true record:=true bag:=/tmp/run.bag

  Who may talk to the rig: ROS 1 has no authentication; anyone who reaches
  the master can command the rig.  The nodes this file starts default to the
  loopback interface (ROS_IP = 127.0.0.1 unless the caller sets ROS_IP;
  ROS_HOSTNAME, which takes precedence, is passed through when set).  The
  master (roscore started by roslaunch) takes ROS_IP / ROS_HOSTNAME from the
  caller's environment, not from a launch file, so start it on loopback with
      ROS_IP=127.0.0.1 ROS_HOSTNAME=localhost ROS_MASTER_URI=http://localhost:11311 roslaunch granular_drag drag.launch
  To open the rig to a trusted network, export ROS_IP=<this host's address on
  that network> (and unset ROS_HOSTNAME, or set it to a name that resolves
  there) before roslaunch; see README, "Who may talk to the rig".
  Stop with Ctrl-C (SIGINT) so that rosbag closes the bag.
-->
<launch>
  <!-- scene file (YAML, the same files as granular_drag_sim) -->
  <arg name="scene" default="$(find granular_drag)/config/paper_phi080.yaml"/>
  <!-- optional second YAML file whose keys override the scene's -->
  <arg name="scene_overrides" default=""/>
  <!-- initial drag force [kn d]; empty: the scene's drag_force -->
  <arg name="drag_force" default=""/>
  <!-- stress windows per t0 of sim time [1/t0] (the scene's output.stress_rate, 0.02: the first grid
       after 50 t0); e.g. 1 for a first stress grid after 1 t0.  Empty: the scene's -->
  <arg name="stress_rate" default=""/>
  <arg name="rviz" default="false"/>
  <!-- true: rviz runs on a virtual X display (Xvfb), for servers and screenshots -->
  <arg name="headless" default="false"/>
  <arg name="record" default="false"/>
  <!-- bag file written when record is true (a relative path is relative to ROS_HOME).  Empty: one per
       rig, from the namespace and node_name as the checkpoint's (granular_drag.bag; rig1.granular_drag.bag
       in namespace rig1).  A bag another launch is recording ends this launch (scripts/record_bag.sh) -->
  <arg name="bag" default=""/>
  <!-- true: every node runs on sim time (the ROS time of /clock) -->
  <arg name="use_sim_time" default="true"/>
  <!-- true: this rig publishes /clock.  With several rigs on one master exactly one sets it
       (launch/multi_rig.launch); a publishing rig that finds another /clock publisher warns -->
  <arg name="publish_clock" default="true"/>
  <!-- tf frames <frame_prefix>/bed and <frame_prefix>/intruder; "auto": the tf_prefix parameter,
       else the namespace without the leading / (plain bed / intruder in the root namespace) -->
  <arg name="frame_prefix" default="auto"/>
  <!-- node parameters (README, "The ROS rig"); empty: the node's own default, declared once in the
       node (src/io/node_params.cpp), not here -->
  <arg name="real_time_factor" default=""/>
  <arg name="clock_rate" default=""/>
  <arg name="clock_max_wall_rate" default=""/>
  <arg name="marker_max_wall_rate" default=""/>
  <arg name="marker_rate" default=""/>
  <arg name="marker_color" default=""/>
  <arg name="stress_marker_component" default=""/>
  <arg name="command_timeout" default=""/>
  <arg name="start_paused" default=""/>
  <!-- lockstep and sync mode (README, "Lockstep control") -->
  <arg name="max_step_count" default=""/>
  <arg name="sync_mode" default=""/>
  <arg name="sync_period" default=""/>
  <arg name="sync_timeout" default=""/>
  <!-- checkpoints: file the save_checkpoint service writes (empty: one per node, from its name, e.g.
       granular_drag.ckpt, rig1.granular_drag.ckpt in namespace rig1); a checkpoint to start from (empty: a new packing) -->
  <arg name="checkpoint_path" default=""/>
  <arg name="resume_from" default=""/>
  <arg name="node_name" default="granular_drag"/>
  <!-- headless rviz only: write a screenshot of its display to this PNG after screenshot_delay wall seconds -->
  <arg name="screenshot" default=""/>
  <arg name="screenshot_delay" default="10"/>

  <!-- loopback unless the caller asks for another interface (ROS_IP / ROS_HOSTNAME in the environment) -->
  <env name="ROS_IP" value="$(optenv ROS_IP 127.0.0.1)"/>

  <param name="/use_sim_time" value="$(arg use_sim_time)"/>

  <!-- what record:=true records (names relative to the launch namespace); the rig waits until the
       recorder is connected on all of them before it starts (its ~wait_for_subscribers) -->
  <arg name="recorded_topics" value="intruder/velocity intruder/pose intruder/wrench stress_grid surface_stress scene /tf /diagnostics"/>

  <!-- Master loss (README): when the master is restarted under it, the node logs a FATAL and exits with
       status 2, and required="true" ends this launch.  respawn="true" would not help on its own: the new
       master has none of the parameters this file set, so start the launch again instead. -->
  <!-- clear_params: what an earlier launch left under ~ on a long-lived master (a
       record:=true run's ~wait_for_subscribers, a bad ~frame_prefix, ~scene keys) does
       not carry over into this run -->
  <node pkg="granular_drag" type="granular_drag_node" name="$(arg node_name)" output="screen" required="true"
        clear_params="true">
    <rosparam command="load" file="$(arg scene)" ns="scene"/>
    <rosparam if="$(eval arg('scene_overrides') != '')" command="load" file="$(arg scene_overrides)" ns="scene"/>
    <param if="$(eval arg('drag_force') != '')" name="scene/drag_force" type="double" value="$(arg drag_force)"/>
    <param if="$(eval arg('stress_rate') != '')" name="scene/output/stress_rate" type="double" value="$(arg stress_rate)"/>
    <param if="$(eval arg('real_time_factor') != '')" name="real_time_factor" type="double" value="$(arg real_time_factor)"/>
    <param if="$(eval arg('clock_rate') != '')" name="clock_rate" type="double" value="$(arg clock_rate)"/>
    <param if="$(eval arg('clock_max_wall_rate') != '')" name="clock_max_wall_rate" type="double" value="$(arg clock_max_wall_rate)"/>
    <param if="$(eval arg('marker_max_wall_rate') != '')" name="marker_max_wall_rate" type="double" value="$(arg marker_max_wall_rate)"/>
    <param if="$(eval arg('marker_rate') != '')" name="marker_rate" type="double" value="$(arg marker_rate)"/>
    <param if="$(eval arg('marker_color') != '')" name="marker_color" type="str" value="$(arg marker_color)"/>
    <param if="$(eval arg('stress_marker_component') != '')" name="stress_marker_component" type="str" value="$(arg stress_marker_component)"/>
    <param if="$(eval arg('command_timeout') != '')" name="command_timeout" type="double" value="$(arg command_timeout)"/>
    <param if="$(eval arg('start_paused') != '')" name="start_paused" type="bool" value="$(arg start_paused)"/>
    <param if="$(eval arg('max_step_count') != '')" name="max_step_count" type="int" value="$(arg max_step_count)"/>
    <param if="$(eval arg('sync_mode') != '')" name="sync_mode" type="bool" value="$(arg sync_mode)"/>
    <param if="$(eval arg('sync_period') != '')" name="sync_period" type="double" value="$(arg sync_period)"/>
    <param if="$(eval arg('sync_timeout') != '')" name="sync_timeout" type="double" value="$(arg sync_timeout)"/>
    <param if="$(eval arg('checkpoint_path') != '')" name="checkpoint_path" type="str" value="$(arg checkpoint_path)"/>
    <param name="publish_clock" type="bool" value="$(arg publish_clock)"/>
    <param if="$(eval arg('frame_prefix') != 'auto')" name="frame_prefix" type="str" value="$(arg frame_prefix)"/>
    <param if="$(eval arg('resume_from') != '')" name="resume_from" type="str" value="$(arg resume_from)"/>
    <param if="$(arg record)" name="wait_for_subscribers" type="str" value="$(arg recorded_topics)"/>
  </node>

  <!-- rviz's fixed frame follows an explicit frame_prefix -->
  <arg name="rviz_fixed_frame" value="$(eval '' if arg('frame_prefix') == 'auto' or arg('frame_prefix') == '' else '-f ' + arg('frame_prefix').strip('/') + '/bed')"/>
  <group if="$(arg rviz)">
    <node unless="$(arg headless)" pkg="rviz" type="rviz" name="rviz"
          args="-d $(find granular_drag)/rviz/drag.rviz $(arg rviz_fixed_frame)"/>
    <node if="$(arg headless)" pkg="rviz" type="rviz" name="rviz"
          launch-prefix="$(find granular_drag)/scripts/rviz_screenshot.sh --headless-exec"
          args="-d $(find granular_drag)/rviz/drag.rviz $(arg rviz_fixed_frame)">
      <env name="GD_RVIZ_SHOT" value="$(arg screenshot)"/>
      <env name="GD_RVIZ_SHOT_DELAY" value="$(arg screenshot_delay)"/>
    </node>
  </group>

  <!-- every topic of the rig (recorded_topics above).  Not /clock: rosbag stores each
       message at its receipt time in ROS time, which is sim time here, and "rosbag play" with its clock option makes a
       monotonic /clock from those times; a recorded /clock would be replayed besides it and jump back.
       Required: a recording asked for that cannot start (a directory that does not exist, no permission)
       ends the launch instead of leaving the rig running unrecorded. -->
  <node if="$(arg record)" pkg="rosbag" type="record" name="record" required="true"
        launch-prefix="$(find granular_drag)/scripts/record_bag.sh" args="$(arg recorded_topics)">
    <env name="GD_BAG" value="$(arg bag)"/>
    <env name="GD_NODE" value="$(arg node_name)"/>
  </node>
</launch>
