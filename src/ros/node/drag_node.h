// DragNode: the thin ROS shell around the ROS-free rig (core/rig.h), split as
// costmap_2d splits its wrapper:
//   RigController  (core/rig.h)          commands + watchdog, pacing, pause /
//                                         step / reset, the sim loop over the
//                                         core Scheduler, on its own thread
//   Visualiser     (visualiser.h)        markers, heat map, colour maps, tf
//   PublishQueue   (publish_queue.h)     the publish thread
//   NodeParams     (io/node_params.h)    the parameter table, as data
//   RigServices    (rig_services.h)      step, advance (action), reset,
//                                         save_checkpoint: typed, lockstep
//   DragNode       (this file)           parameters, topics, pause/resume,
//                                         diagnostics; the rig's RigOutput
// It holds no physics: the scene comes from ~scene/... through the scene key
// table (setKey + validateSceneFile), the messages from ros_conversions.h.
// Threads: the rig's sim thread (never calls ROS: it fills publish jobs),
// the publish thread, and the spinner (AsyncSpinner, 2 threads: subscribers,
// services, wall timers for diagnostics and subscriber-count polling).
#pragma once

#include <diagnostic_updater/diagnostic_updater.h>
#include <ros/ros.h>
#include <std_msgs/Float64.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>

#include <atomic>
#include <memory>
#include <string>
#include <vector>

#include "granular_drag/core/rig.h"
#include "granular_drag/io/node_params.h"
#include "granular_drag/io/scene_file.h"
#include "graph_watch.h"
#include "publish_queue.h"
#include "reconfigure.h"
#include "rig_names.h"
#include "rig_services.h"
#include "visualiser.h"

namespace granular_drag {

class DragNode : private RigOutput {
 public:
  DragNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~DragNode() override;
  // Reads and checks the parameters, builds (or resumes) the engine; on a bad
  // parameter it logs ROS_FATAL naming it, its value and its range and
  // returns false.
  bool init();
  void start();     // the sim and publish threads
  void shutdown();  // stops and joins them

 private:
  bool readParams();
  bool readScene(SceneFile& sf, std::vector<std::string>& given);
  bool checkSyncPeriod(double dt) const;
  void advertise();

  // RigOutput: on the sim thread; each result becomes a publish job
  void intruder(const IntruderSample& s) override;
  void stress(const StressWindow& w) override;
  void clock(double sim_time) override;
  void markers(const Engine& e, bool contacts) override;
  void flush(double wall_now, bool force) override { queue_->flush(wall_now, force); }
  void log(RigLog level, const std::string& text) override;

  // ROS callbacks (spinner threads)
  void onForce(const std_msgs::Float64ConstPtr& m);
  void onVelocity(const std_msgs::Float64ConstPtr& m);
  bool onPause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onResume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  void pollSubscribers(const ros::WallTimerEvent&);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& st);

  ros::NodeHandle nh_, pnh_;
  NodeParams p_;
  SceneFile sf_;
  std::string scene_yaml_;
  bool use_sim_time_ = false;
  double lx_ = 1.0;            // the bed's length, for the intruder's wrapped tf frame
  double velocity_rate_ = 0;   // intruder samples per t0 in force (sync mode: 1/~sync_period)
  RigFrames frames_;           // <frame_prefix>/bed, <frame_prefix>/intruder
  bool pub_clock_on_ = false;  // use_sim_time and ~publish_clock
  GraphWatch graph_;
  std::vector<std::string> wait_topics_;  // ~wait_for_subscribers, resolved
  std::atomic<bool> waiting_{false};      // start() waits for them (the diagnostics say so)
  RigReconfigure reconf_;                 // dynamic_reconfigure (started with the rig)

  std::unique_ptr<RigController> rig_;
  std::unique_ptr<PublishQueue> queue_;
  Visualiser vis_;
  std::atomic<bool> want_stress_markers_{false}, want_stress_legend_{false};

  ros::Publisher pub_vel_, pub_pose_, pub_wrench_, pub_grid_, pub_surface_, pub_scene_;
  ros::Publisher pub_particles_, pub_stress_markers_, pub_stress_legend_, pub_clock_;
  ros::Subscriber sub_force_, sub_velocity_;
  ros::ServiceServer srv_pause_, srv_resume_;
  std::unique_ptr<RigServices> services_;
  ros::WallTimer poll_timer_, diag_timer_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
};

}  // namespace granular_drag
