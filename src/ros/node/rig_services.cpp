// The rig's lockstep and typed services (see rig_services.h).
#include "rig_services.h"

#include <chrono>
#include <cmath>
#include <cstdio>

#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/file_checks.h"

namespace granular_drag {

namespace {

void fill(const RigAdvanceResult& r, RigState& m) {
  m.x = r.intruder.x;
  m.y = r.intruder.y;
  m.theta = r.intruder.angle;  // integrated from the spin (State::intruder_angle); 0 after reset
  m.vx = r.intruder.vx;
  m.vy = r.intruder.vy;
  m.w = r.intruder.w;
  m.fx = r.intruder.fx;
  m.fy = r.intruder.fy;
  m.torque = r.intruder.torque;
  m.mode = r.mode;
  m.command = r.command;
}

}  // namespace

std::string RigServices::toRigCommand(const DriveCommand& m, RigCommand& out) {
  out = RigCommand{};
  switch (m.mode) {
    case DriveCommand::KEEP:
      return "";
    case DriveCommand::FORCE:
      out.mode = DriveMode::Force;
      break;
    case DriveCommand::VELOCITY:
      out.mode = DriveMode::Velocity;
      break;
    case DriveCommand::HELD:
      out.mode = DriveMode::Held;
      break;
    default:
      return "command.mode = " + std::to_string(m.mode) +
             " is invalid: valid 0 (KEEP), 1 (FORCE), 2 (VELOCITY), 3 (HELD)";
  }
  out.set = true;
  out.value = m.value;
  return "";
}

RigServices::RigServices(ros::NodeHandle nh, RigController& rig, Config cfg)
    : rig_(rig), cfg_(std::move(cfg)), seed_(cfg_.seed), nh_(nh), step_nh_(nh), action_nh_(nh) {
  step_nh_.setCallbackQueue(&step_queue_);
  action_nh_.setCallbackQueue(&action_queue_);
  srv_step_ = step_nh_.advertiseService("step", &RigServices::onStep, this);
  srv_reset_ = nh_.advertiseService("reset", &RigServices::onReset, this);
  srv_save_ = nh_.advertiseService("save_checkpoint", &RigServices::onSave, this);
  action_ = std::make_unique<AdvanceServer>(
      action_nh_, "advance", [this](GoalHandle g) { onGoal(g); }, [this](GoalHandle g) { onCancel(g); },
      false);
  action_->start();
  step_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &step_queue_);
  action_spinner_ = std::make_unique<ros::AsyncSpinner>(1, &action_queue_);
  step_spinner_->start();
  action_spinner_->start();
}

RigServices::~RigServices() {
  // the rig has stopped (DragNode::shutdown): a running goal ends with
  // "rig shutting down"; wait for its reply before the server goes
  std::thread t;
  {
    std::lock_guard<std::mutex> lk(goal_mu_);
    if (goal_handle_) goal_handle_->cancel();
    t = std::move(goal_thread_);
  }
  if (t.joinable()) t.join();
  if (step_spinner_) step_spinner_->stop();
  if (action_spinner_) action_spinner_->stop();
  action_.reset();
}

bool RigServices::onStep(Step::Request& req, Step::Response& res) {
  RigCommand cmd;
  const std::string bad = toRigCommand(req.command, cmd);
  // a command the rig cannot read (an unknown mode) is refused with the
  // rig's state as it is, as every other refusal is: the rig's own refusal
  // of 0 steps carries it (nothing runs), under this message
  RigAdvanceResult r = bad.empty() ? rig_.advance(req.steps, cmd) : rig_.advance(0, RigCommand{});
  if (!bad.empty()) {
    r.ok = false;
    const size_t info = r.message.find('\n');  // the rig's state, after its own reason
    r.message = bad + (info == std::string::npos ? std::string() : r.message.substr(info));
  }
  res.success = r.ok;
  res.message = r.message;
  res.sim_time = r.sim_time;
  res.step = r.step;
  res.steps_done = r.steps_done;
  fill(r, res.intruder);
  return true;
}

// The action server's thread: accept or reject, at once.
void RigServices::onGoal(GoalHandle gh) {
  AdvanceResult result;
  RigCommand cmd;
  // what the rig would refuse at the start (an unknown mode, 0 steps or
  // above ~max_step_count, a NaN or out-of-range value) is REJECTED here,
  // every such goal alike; they had been accepted and then ABORTED
  std::string bad = toRigCommand(gh.getGoal()->command, cmd);
  if (bad.empty()) bad = rig_.checkAdvance(gh.getGoal()->steps, cmd);
  if (!bad.empty()) {
    result.message = bad;
    gh.setRejected(result, bad);
    return;
  }
  std::lock_guard<std::mutex> lk(goal_mu_);
  if (goal_active_) {
    result.message = "another advance is running (goal " + goal_id_ +
                     "): cancel that goal, or pause, before sending a new one";
    gh.setRejected(result, result.message);
    return;
  }
  if (goal_thread_.joinable()) goal_thread_.join();  // the last one has replied: its thread is ending
  goal_active_ = true;
  goal_id_ = gh.getGoalID().id;
  goal_handle_ = std::make_shared<RigAdvanceHandle>();
  gh.setAccepted();
  goal_thread_ = std::thread([this, gh] { runAdvance(gh); });
}

void RigServices::onCancel(GoalHandle gh) {
  std::lock_guard<std::mutex> lk(goal_mu_);
  if (goal_active_ && gh.getGoalID().id == goal_id_ && goal_handle_) goal_handle_->cancel();
}

void RigServices::runAdvance(GoalHandle gh) {
  const AdvanceGoal goal = *gh.getGoal();
  std::shared_ptr<RigAdvanceHandle> handle;
  {
    std::lock_guard<std::mutex> lk(goal_mu_);
    handle = goal_handle_;
  }
  RigCommand cmd;
  toRigCommand(goal.command, cmd);  // checked in onGoal
  auto fut = rig_.advanceAsync(goal.steps, cmd, handle);
  // feedback about 10 times a wall second; a cancel reaches the sim thread
  // at once (onCancel) and takes effect at the next chunk (<= 32 steps)
  uint64_t last_done = ~0ull;
  // (a stop request ends it through the rig: "rig shutting down")
  while (fut.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    const RigAdvanceResult p = handle->progress();
    if (p.steps_done != last_done && p.steps_done > 0) {
      AdvanceFeedback fb;
      fb.sim_time = p.sim_time;
      fb.steps_done = p.steps_done;
      fb.speed = std::hypot(p.intruder.vx, p.intruder.vy);
      gh.publishFeedback(fb);
      last_done = p.steps_done;
    }
  }
  const RigAdvanceResult r = rig_.wait(fut);
  AdvanceResult result;
  result.success = r.ok;
  result.message = r.message;
  result.cancelled = r.cancelled;
  result.sim_time = r.sim_time;
  result.step = r.step;
  result.steps_done = r.steps_done;
  fill(r, result.intruder);
  const bool by_caller = r.cancelled && handle->cancelRequested() &&
                         gh.getGoalStatus().status == actionlib_msgs::GoalStatus::PREEMPTING;
  {
    // the end of the goal and the server's state change together: a goal
    // sent right after this reply is accepted
    std::lock_guard<std::mutex> lk(goal_mu_);
    if (r.ok)
      gh.setSucceeded(result, "done");
    else if (by_caller)
      gh.setCanceled(result, r.message);  // PREEMPTED: its own client cancelled it
    else
      gh.setAborted(result, r.message);
    goal_active_ = false;
    goal_handle_.reset();
  }
}

bool RigServices::onReset(Reset::Request& req, Reset::Response& res) {
  uint64_t seed;
  {
    std::lock_guard<std::mutex> lk(seed_mu_);
    seed = req.seed != 0 ? req.seed : seed_;
  }
  const RigReply r = rig_.reset(seed);
  if (r.ok) {
    std::lock_guard<std::mutex> lk(seed_mu_);
    seed_ = seed;
  }
  res.success = r.ok;
  res.message = r.message;
  res.seed = seed;
  res.sim_time = rig_.stats().sim_time;  // the reset forced a fresh copy
  return true;
}

// Saves the full state between two steps; resume with ~resume_from.
bool RigServices::onSave(SaveCheckpoint::Request& req, SaveCheckpoint::Response& res) {
  const std::string path = req.path.empty() ? cfg_.checkpoint_path : absolutePath(req.path);
  const std::string yaml = cfg_.scene_yaml;
  double t = 0;
  const RigReply r = rig_.call([path, yaml, &t](const Engine& e) {
    t = e.time();
    try {
      saveCheckpoint(e, yaml, path);
    } catch (const std::exception& ex) {
      return RigReply{false, std::string("checkpoint failed: ") + ex.what()};
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, " at sim time %.9g (step %llu)", e.time(),
                  static_cast<unsigned long long>(e.stepCount()));
    return RigReply{true, "saved " + path + buf};
  });
  res.success = r.ok;
  res.message = r.message;
  res.path = path;
  res.sim_time = t;
  return true;
}

}  // namespace granular_drag
