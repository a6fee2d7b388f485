// RigServices: the rig's lockstep and typed services (issue 11), over the
// ROS-free RigController's advance() (core/rig.h):
//   step             granular_drag/Step: one control period (command, K steps, state)
//   advance          actionlib granular_drag/Advance: a long advance with feedback and cancel
//   reset            granular_drag/Reset: a new packing from a seed
//   save_checkpoint  granular_drag/SaveCheckpoint: the full state to a file
// Threads: `step` has a callback queue and a spinner thread of its own, the
// action server another (its goal and cancel callbacks) plus one thread per
// accepted goal, so a long advance never holds the spinner that serves
// pause / resume / reset and the diagnostics timer.  The rig runs every
// advance in chunks on its sim thread; pause, resume and reset cancel it.
//
// One advance at a time: a goal that arrives while one runs is rejected,
// naming the running one (actionlib's SimpleActionServer would preempt the
// running goal instead, so any client could end another's long advance and
// its owner would read "cancelled by its caller").  Only a cancel of the
// running goal's own id, pause, resume or reset end it early.
#pragma once

#include <actionlib/server/action_server.h>
#include <ros/callback_queue.h>
#include <ros/ros.h>

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "granular_drag/AdvanceAction.h"
#include "granular_drag/Reset.h"
#include "granular_drag/SaveCheckpoint.h"
#include "granular_drag/Step.h"
#include "granular_drag/core/rig.h"

namespace granular_drag {

class RigServices {
 public:
  struct Config {
    uint64_t seed = 1;            // the scene's seed (Reset's 0 keeps the current one)
    std::string checkpoint_path;  // SaveCheckpoint's default file
    std::string scene_yaml;       // written into every checkpoint
  };
  // Advertises the services and starts the action server under nh's namespace.
  RigServices(ros::NodeHandle nh, RigController& rig, Config cfg);
  ~RigServices();
  RigServices(const RigServices&) = delete;
  RigServices& operator=(const RigServices&) = delete;

  // A DriveCommand as the rig's command; "" or what is wrong with its mode.
  static std::string toRigCommand(const DriveCommand& m, RigCommand& out);

 private:
  bool onStep(Step::Request& req, Step::Response& res);
  bool onReset(Reset::Request& req, Reset::Response& res);
  bool onSave(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res);
  using AdvanceServer = actionlib::ActionServer<AdvanceAction>;
  using GoalHandle = AdvanceServer::GoalHandle;
  void onGoal(GoalHandle gh);
  void onCancel(GoalHandle gh);
  void runAdvance(GoalHandle gh);  // a goal's thread

  RigController& rig_;
  Config cfg_;
  std::mutex seed_mu_;
  uint64_t seed_;

  ros::NodeHandle nh_, step_nh_, action_nh_;
  ros::CallbackQueue step_queue_, action_queue_;
  std::unique_ptr<ros::AsyncSpinner> step_spinner_, action_spinner_;
  ros::ServiceServer srv_step_, srv_reset_, srv_save_;
  std::unique_ptr<AdvanceServer> action_;
  // the running goal (goal_mu_): its id, its rig handle (a cancel reaches
  // the sim thread at once), and the thread that runs it
  std::mutex goal_mu_;
  bool goal_active_ = false;
  std::string goal_id_;
  std::shared_ptr<RigAdvanceHandle> goal_handle_;
  std::thread goal_thread_;
};

}  // namespace granular_drag
