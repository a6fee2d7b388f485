// DragNode: the ROS shell around the engine.  It holds no physics: the scene
// comes from ~scene/... through the same key table as the headless tool
// (granular_drag::setKey + validateSceneFile), the messages come from
// ros/ros_conversions.h from the shared core Scheduler, and the engine is only
// ever touched by the simulation thread.
//
// Threads:
//   sim thread     owns Engine + Scheduler; applies commands and service
//                  requests between steps; copies what is to be published
//                  into jobs (no ROS call, no waiting on subscribers) and
//                  hands them over in batches (every 2 ms of wall time at
//                  most, and before it sleeps to hold the real-time factor).
//   publish thread pops jobs from a bounded FIFO (oldest dropped when full,
//                  counted), builds the particle markers from the sim
//                  thread's raw copy, and calls ros::Publisher::publish / tf.
//   spinner        (AsyncSpinner, 2 threads) subscribers, services, wall
//                  timers (diagnostics, subscriber-count polling).
#pragma once

#include <ros/ros.h>

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include <diagnostic_updater/diagnostic_updater.h>
#include <std_msgs/Float64.h>
#include <std_srvs/Trigger.h>
#include <tf2_ros/transform_broadcaster.h>
#include <visualization_msgs/MarkerArray.h>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/scheduler.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

// Node parameters beyond the scene (all private, read once at start).
struct NodeParams {
  double real_time_factor = 1.0;   // sim t0 per wall second; 0: as fast as possible
  double clock_rate = 10.0;        // /clock messages per t0 of sim time
  double clock_max_wall_rate = 1000.0;  // at most this many timed /clock messages per wall second [Hz]
  double marker_max_wall_rate = 30.0;   // at most this many `particles` snapshots per wall second [Hz]
  double marker_rate = 5.0;        // particles MarkerArray per t0 of sim time
  std::string marker_color = "speed";  // speed | pressure
  std::string stress_marker_component = "pressure";  // contact_xx .. kinetic_yy | pressure
  double command_timeout = 0.0;    // t0 of sim time without a valid command -> force 0; 0: off
  double max_drag_force = 10.0;    // |drag_force| accepted [kn d]
  double max_drag_velocity = 10.0; // |drag_velocity| accepted [d/t0]
  double diagnostic_period = 1.0;  // wall seconds between /diagnostics
  bool start_paused = false;
  int publish_queue = 2000;        // jobs buffered for the publish thread before the oldest is dropped
};

// Stats copied out of the sim thread for /diagnostics.
struct RigStats {
  double sim_time = 0, dt = 0;
  uint64_t step = 0;
  double rtf_measured = 0, particle_steps_per_s = 0;
  double max_overlap = 0, max_overlap_seen = 0;
  double energy_residual = 0, energy_relative_residual = 0;
  bool ledger = false;
  std::string mode = "force";
  double command = 0;
  bool paused = false;
  bool watchdog_tripped = false;
  uint64_t stress_snapshots = 0, stress_messages = 0, marker_snapshots = 0, pressure_records = 0;
  uint64_t resets = 0;
};

struct MarkerSnapshot;

class DragNode {
 public:
  DragNode(ros::NodeHandle nh, ros::NodeHandle pnh);
  ~DragNode();
  // Builds the scene from parameters and validates it; on a bad parameter it
  // logs ROS_FATAL with the SceneError message and returns false.
  bool init();
  void start();     // starts the sim and publish threads
  void shutdown();  // stops and joins them

 private:
  class Sink;
  friend class Sink;

  // ---- setup
  bool readScene(SceneFile& sf);
  void readParams();
  void advertise();

  // ---- sim thread
  void simLoop();
  void applyPending();
  void runSteps(uint64_t n, bool paced);
  void afterChunk();
  void publishClock();
  void publishClockTick(double now);  // the timed tick, capped at ~clock_max_wall_rate
  void snapshotMarkers(bool have_contacts);
  void buildParticleMarkers(const MarkerSnapshot& snap, visualization_msgs::MarkerArray& arr);
  void updateStats(double wall_now);

  // ---- publish thread
  void pushJob(std::function<void()> job);
  void setMarkerJob(std::function<void()> job);
  void flushJobs(double wall_now);  // sim thread: hands batch_ to the publish thread
  void publishLoop();

  // ---- ROS callbacks (spinner threads)
  void onForce(const std_msgs::Float64ConstPtr& m);
  void onVelocity(const std_msgs::Float64ConstPtr& m);
  bool onPause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onResume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onStep(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  bool onSaveCheckpoint(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res);
  void pollSubscribers(const ros::WallTimerEvent&);
  void diagnose(diagnostic_updater::DiagnosticStatusWrapper& st);
  // Runs `fn` on the sim thread between steps and waits for it.
  std::string runOnSim(std::function<std::string()> fn);

  ros::NodeHandle nh_, pnh_;
  NodeParams p_;
  SceneFile sf_;
  std::string scene_yaml_;
  std::unique_ptr<Engine> engine_;
  std::unique_ptr<Scheduler> scheduler_;
  std::vector<std::string> scene_overrides_;  // the ~scene keys given, as key=value (resume)
  std::unique_ptr<Sink> sink_;

  ros::Publisher pub_vel_, pub_pose_, pub_wrench_, pub_grid_, pub_surface_, pub_scene_;
  ros::Publisher pub_particles_, pub_stress_markers_, pub_clock_;
  ros::Subscriber sub_force_, sub_velocity_;
  ros::ServiceServer srv_pause_, srv_resume_, srv_reset_, srv_step_, srv_save_;
  std::string checkpoint_path_;
  ros::WallTimer poll_timer_, diag_timer_;
  std::unique_ptr<diagnostic_updater::Updater> updater_;
  std::unique_ptr<tf2_ros::TransformBroadcaster> tf_;
  bool use_sim_time_ = false;

  // subscriber interest, polled by a wall timer, read by the sim thread
  std::atomic<bool> want_stress_{false}, want_stress_markers_{false}, want_markers_{false};
  std::atomic<bool> marker_in_flight_{false};

  // commands from subscribers (mutex cmd_mu_)
  std::mutex cmd_mu_;
  bool cmd_pending_ = false;
  DriveMode cmd_mode_ = DriveMode::Force;
  double cmd_value_ = 0;
  std::atomic<uint64_t> rejected_{0}, accepted_{0};

  // requests run on the sim thread (mutex req_mu_)
  std::mutex req_mu_;
  std::condition_variable req_cv_;
  std::deque<std::function<void()>> requests_;
  bool paused_ = false;          // sim thread's view; changed only by requests
  std::atomic<bool> stop_{false};

  // sim-thread-only bookkeeping
  double last_cmd_time_ = 0;     // sim time of the last valid command
  bool watchdog_tripped_ = false;
  double pace_wall0_ = 0, pace_sim0_ = 0;
  double stats_wall_ = 0, stats_sim_ = 0;
  uint64_t stats_steps_ = 0;
  uint64_t marker_snapshots_ = 0, pressure_records_ = 0, resets_ = 0;
  std::atomic<uint64_t> stress_messages_{0};

  std::mutex stats_mu_;
  RigStats stats_;
  std::string health_error_;  // set when the engine's health guard stopped it (guarded by stats_mu_)

  // publish queue
  std::mutex pub_mu_;
  std::condition_variable pub_cv_;
  std::deque<std::function<void()>> jobs_;
  std::function<void()> marker_job_;
  std::atomic<uint64_t> dropped_{0};
  std::vector<std::function<void()>> batch_;  // sim thread only: jobs not yet handed over
  double last_flush_wall_ = 0;                // sim thread only
  double last_clock_wall_ = -1e300;           // sim thread only: wall time of the last timed tick
  double last_marker_wall_ = -1e300;          // sim thread only: wall time of the last marker snapshot
  std::unique_ptr<MarkerSnapshot> marker_snap_;  // filled by the sim thread while no marker job is in flight
  visualization_msgs::MarkerArray marker_arr_;   // publish thread only, reused
  std::vector<float> marker_val_;                // publish thread only

  std::thread sim_thread_, pub_thread_;
};

}  // namespace granular_drag
