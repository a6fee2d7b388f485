// The node's ROS shell (see drag_node.h): parameters, topics, services,
// diagnostics.  The drag command path: onForce / onVelocity ->
// RigController::command -> Engine::command at the next step boundary.
#include "drag_node.h"

#include <ros/names.h>
#include <rosgraph_msgs/Clock.h>
#include <xmlrpcpp/XmlRpcException.h>

#include <algorithm>
#include <boost/make_shared.hpp>
#include <chrono>
#include <climits>
#include <cstdio>
#include <sstream>

#include "granular_drag/core/packing.h"
#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/file_checks.h"
#include "granular_drag/io/message_text.h"
#include "granular_drag/io/output_rates.h"
#include "granular_drag/ros/ros_conversions.h"
#include "param_reader.h"
#include "stop_request.h"

namespace granular_drag {

namespace {

// The longest ~frame_prefix: a frame name goes into every stamped message.
constexpr size_t kMaxFramePrefix = 256;

double wallNow() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

}  // namespace

DragNode::DragNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {}

DragNode::~DragNode() { shutdown(); }

// ---------------------------------------------------------------- setup
bool DragNode::readParams() {
  const std::string err = readNodeParams(pnh_, p_);
  if (!err.empty()) {
    ROS_FATAL("%s", err.c_str());
    return false;
  }
  // A parameter the node does not know is ignored with a WARN saying what
  // was meant (~drag_force for ~scene/drag_force, a misspelt name). Known
  // besides the table: ~scene, what init() sets for clients (dt, box/*,
  // n_particles), dynamic_reconfigure's copies, a private ~tf_prefix.
  std::vector<std::string> own = RigReconfigure::paramNames();
  own.insert(own.end(), {"scene", "dt", "box", "n_particles", "tf_prefix"});
  for (const std::string& w : ignoredParamWarnings(pnh_, own)) ROS_WARN("%s", w.c_str());
  ros::param::param("/use_sim_time", use_sim_time_, false);
  pub_clock_on_ = use_sim_time_ && p_.publish_clock;
  // one rig among several on a master: its own frames and checkpoint file
  const std::string prefix = framePrefix(pnh_);
  std::string why;
  if (!prefix.empty() && !ros::names::validate(prefix, why)) {  // frames are names: no spaces, no '!'
    ROS_FATAL("invalid parameter ~frame_prefix = '%s': not a valid ROS name (%s)", shown(prefix).c_str(),
              why.c_str());
    return false;
  }
  if (prefix.size() > kMaxFramePrefix) {  // a 1 MB prefix went into every message's frame_id
    ROS_FATAL("invalid parameter ~frame_prefix = '%s': %zu characters, at most %zu", shown(prefix).c_str(),
              prefix.size(), kMaxFramePrefix);
    return false;
  }
  frames_ = rigFrames(prefix);
  vis_.setFrame(frames_.bed);
  // checkpoint files are named absolutely (in replies and logs): a client
  // elsewhere than the node's cwd ($ROS_HOME under roslaunch) finds them
  if (p_.checkpoint_path.empty()) {
    p_.checkpoint_path = absolutePath(defaultCheckpointPath(ros::this_node::getName()));
  } else {
    if (p_.checkpoint_path.size() > PATH_MAX) {  // (a 1 MB one gave a 3 MB FATAL line)
      ROS_FATAL("invalid parameter ~checkpoint_path = '%s': %zu characters, above the %d of a path",
                shown(p_.checkpoint_path).c_str(), p_.checkpoint_path.size(), PATH_MAX);
      return false;
    }
    p_.checkpoint_path = absolutePath(p_.checkpoint_path);
    try {  // an output named by the user is checked before the work starts
      checkOutputPath(p_.checkpoint_path, "checkpoint");
    } catch (const FileError& e) {
      ROS_FATAL("invalid parameter ~checkpoint_path = '%s': %s", p_.checkpoint_path.c_str(), e.what());
      return false;
    }
  }
  // the topics the start waits on, resolved now: a bad name stops the node before the packing
  std::istringstream topics(p_.wait_for_subscribers);
  for (std::string t; topics >> t;) {
    try {
      wait_topics_.push_back(nh_.resolveName(t));
    } catch (const ros::InvalidNameException& e) {
      ROS_FATAL("invalid parameter ~wait_for_subscribers = '%s': '%s' is not a topic name (%s)",
                p_.wait_for_subscribers.c_str(), t.c_str(), e.what());
      return false;
    }
  }
  ROS_INFO("frames %s, %s; /clock %s; default checkpoint file %s", frames_.bed.c_str(),
           frames_.intruder.c_str(), pub_clock_on_ ? "published" : "not published",
           p_.checkpoint_path.c_str());
  return true;
}

// ~scene through the scene key table; `given` collects the keys set
// (key=value), the overrides of a resumed run.
bool DragNode::readScene(SceneFile& sf, std::vector<std::string>& given) {
  std::string where = "~scene";
  try {
    bool present = false;
    const auto kv = sceneParams(pnh_, present);
    if (!present) ROS_WARN("no ~scene parameters: running the built-in default scene");
    for (const auto& [key, text] : kv) {
      where = "~scene/" + key;
      std::replace(where.begin(), where.end(), '.', '/');
      setKey(sf, key, text);
      given.push_back(key + "=" + text);
    }
    where = "~scene";
    validateSceneFile(sf);
  } catch (const SceneError& e) {
    ROS_FATAL("invalid scene parameter %s: %s", where.c_str(), e.what());
    return false;
  } catch (const XmlRpc::XmlRpcException& e) {
    ROS_FATAL("invalid scene parameter %s: %s", where.c_str(), e.getMessage().c_str());
    return false;
  }
  return true;
}

// A control period is a whole number of steps (the scheduler stops at most
// once a step): one shorter than a step is refused, as the scene's rates
// above one per step are (validateSceneFile), naming the limit.
bool DragNode::checkSyncPeriod(double dt) const {
  if (!p_.sync_mode || p_.sync_period <= 0 || p_.sync_period >= dt * (1.0 - 1e-12)) return true;
  ROS_FATAL("invalid parameter ~sync_period = %g: below one step: at least dt = %.6g t0 with this scene",
            p_.sync_period, dt);
  return false;
}

bool DragNode::init() {
  if (!readParams()) return false;
  std::vector<std::string> given;
  if (!readScene(sf_, given)) return false;
  if (p_.resume_from.empty()) {  // before packing (a resumed run's dt is its checkpoint's: below)
    Scene sc = sf_.scene;
    sc.derive();
    if (!checkSyncPeriod(sc.derived.dt)) return false;
  }
  // The packing's hook (core/packing.h), polled every few ms: it stops when
  // the node shuts down (Ctrl-C, SIGTERM, rosnode kill) and logs progress
  // every 3 wall s.  The engine keeps it for reset's packings, so it owns
  // what it reads.
  const auto packing_hook = [last = wallNow()](const PackingProgress& p) mutable {
    if (stopRequested()) return false;
    if (wallNow() - last >= 3.0) {
      last = wallNow();
      ROS_INFO("packing: %s", packingProgressText(p).c_str());
    }
    return true;
  };
  std::unique_ptr<Engine> engine;
  try {
    const double t0 = wallNow();
    if (!p_.resume_from.empty()) {
      // the one resume policy (io/checkpoint.h): the ~scene keys are
      // overrides over the checkpoint's scene
      // the load's hook: as the packing's, it stops when the node shuts
      // down and logs every 3 wall s (a bed of 2e7 grains is 3.6 GB)
      const LoadProgress load_hook = [last = wallNow()](const char* pass, uint64_t done,
                                                        uint64_t total) mutable {
        if (stopRequested()) return false;
        if (wallNow() - last >= 3.0) {
          last = wallNow();
          ROS_INFO("loading checkpoint: %s %.2f of %.2f GiB", pass, done / 1073741824.0,
                   total / 1073741824.0);
        }
        return true;
      };
      Resumed r = resumeRun(p_.resume_from, given, load_hook);
      sf_ = std::move(r.scene);
      engine = std::move(r.engine);
      if (const std::string w = sceneWarnings(sf_); !w.empty()) ROS_WARN("%s", w.c_str());
      engine->setPackingProgress(packing_hook);
      ROS_INFO("resumed from checkpoint %s at sim time %.6g (step %llu)", p_.resume_from.c_str(),
               engine->time(), static_cast<unsigned long long>(engine->stepCount()));
    } else {
      if (const std::string w = sceneWarnings(sf_); !w.empty()) ROS_WARN("%s", w.c_str());
      Scene scene = sf_.scene;
      scene.packing.progress = packing_hook;
      engine = std::make_unique<Engine>(scene);
      ROS_INFO("packing of %d grains ready in %.2f s (phi %.4f, dt %.6g t0)", engine->state().n_grains,
               wallNow() - t0, engine->achievedPhi(), engine->dt());
    }
  } catch (const SceneError& e) {
    ROS_FATAL("invalid scene: %s", e.what());
    return false;
  } catch (const CheckpointError& e) {
    ROS_FATAL("invalid parameter ~resume_from = '%s': %s", p_.resume_from.c_str(), e.what());
    return false;
  } catch (const PackingCancelled&) {
    // a stop request (stop_request.h), or roscpp shut down on its own and its logging with it: plain stderr
    std::fprintf(stderr, "%s: shut down while packing: nothing was simulated\n",
                 ros::this_node::getName().c_str());
    return false;
  } catch (const CheckpointCancelled&) {
    std::fprintf(stderr, "%s: shut down while loading checkpoint %s: nothing was simulated\n",
                 ros::this_node::getName().c_str(), p_.resume_from.c_str());
    return false;
  }
  engine->enableLedger(sf_.run.ledger);
  scene_yaml_ = dumpSceneYaml(sf_);
  lx_ = engine->state().Lx;

  // What a client needs to interpret times and steps.
  pnh_.setParam("dt", engine->dt());
  pnh_.setParam("box/Lx", engine->state().Lx);
  pnh_.setParam("box/Ly", engine->state().Ly);
  pnh_.setParam("n_particles", engine->state().size());

  RigSettings rs;
  rs.real_time_factor = p_.real_time_factor;
  rs.command_timeout = p_.command_timeout;
  rs.max_drag_force = p_.max_drag_force;
  rs.max_drag_velocity = p_.max_drag_velocity;
  rs.clock_rate = p_.clock_rate;
  rs.clock_max_wall_rate = p_.clock_max_wall_rate;
  rs.marker_rate = p_.marker_rate;
  rs.marker_max_wall_rate = p_.marker_max_wall_rate;
  rs.marker_contacts = p_.marker_color == "pressure";
  rs.start_paused = p_.start_paused;
  rs.max_advance_steps = static_cast<uint64_t>(p_.max_step_count);
  rs.sync_mode = p_.sync_mode;
  rs.sync_timeout = p_.sync_timeout;
  if (!p_.resume_from.empty() && !checkSyncPeriod(engine->dt())) return false;  // a fresh run: checked above
  OutputRates rates = outputRates(sf_.run);
  if (p_.sync_mode) {  // a control period ends on each intruder sample
    if (p_.sync_period > 0) rates.velocity_rate = 1.0 / p_.sync_period;
    if (rates.velocity_rate <= 0) {
      ROS_FATAL(
          "invalid parameter ~sync_mode = true: it needs intruder samples (output.velocity_rate > 0 or "
          "~sync_period > 0)");
      return false;
    }
    ROS_INFO("sync mode: one control period of %.6g t0 per command (timeout %g wall s)",
             1.0 / rates.velocity_rate, p_.sync_timeout);
  }
  velocity_rate_ = rates.velocity_rate;
  queue_ = std::make_unique<PublishQueue>(p_.publish_queue);
  rig_ = std::make_unique<RigController>(std::move(engine), rates, rs, static_cast<RigOutput&>(*this));
  advertise();
  return true;
}

void DragNode::advertise() {
  pub_vel_ = nh_.advertise<geometry_msgs::TwistStamped>(topics::kVelocity, 50);
  pub_pose_ = nh_.advertise<geometry_msgs::PoseStamped>(topics::kPose, 50);
  pub_wrench_ = nh_.advertise<geometry_msgs::WrenchStamped>(topics::kWrench, 50);
  pub_grid_ = nh_.advertise<StressGrid>(topics::kStressGrid, 2);
  pub_surface_ = nh_.advertise<SurfaceStress>(topics::kSurfaceStress, 2);
  pub_scene_ = nh_.advertise<std_msgs::String>(topics::kScene, 1, /*latch=*/true);
  pub_particles_ = nh_.advertise<visualization_msgs::MarkerArray>("particles", 1);
  pub_stress_markers_ = nh_.advertise<visualization_msgs::Marker>("stress_markers", 1);
  pub_stress_legend_ = nh_.advertise<visualization_msgs::MarkerArray>("stress_legend", 1);
  // 1000 ticks are 5 s at 200 Hz: a slow subscriber on a loaded machine loses none
  if (pub_clock_on_) pub_clock_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 1000);
  tf_ = std::make_unique<tf2_ros::TransformBroadcaster>();
  pub_scene_.publish(toSceneMsg(scene_yaml_));

  sub_force_ = nh_.subscribe("drag_force", 10, &DragNode::onForce, this);
  sub_velocity_ = nh_.subscribe("drag_velocity", 10, &DragNode::onVelocity, this);
  srv_pause_ = nh_.advertiseService("pause", &DragNode::onPause, this);
  srv_resume_ = nh_.advertiseService("resume", &DragNode::onResume, this);
  services_ = std::make_unique<RigServices>(
      nh_, *rig_, RigServices::Config{sf_.scene.seed, p_.checkpoint_path, scene_yaml_});

  updater_ = std::make_unique<diagnostic_updater::Updater>(nh_, pnh_);
  updater_->setHardwareID("granular_drag");
  updater_->add("rig", this, &DragNode::diagnose);
  // Wall timers: with /use_sim_time the sim clock may run at any rate or stop.
  poll_timer_ = nh_.createWallTimer(ros::WallDuration(0.1), &DragNode::pollSubscribers, this);
  diag_timer_ = nh_.createWallTimer(ros::WallDuration(p_.diagnostic_period),
                                    [this](const ros::WallTimerEvent&) { updater_->force_update(); });
  graph_.start(nh_, use_sim_time_, pub_clock_on_);
}

void DragNode::start() {
  // A recorder that the master lists is not yet connected: what is published
  // before its connection never reaches it (rosbag record beside a rig that
  // ran as fast as possible lost the first 2500-3500 t0 of a 300-grain bed).  So with
  // ~wait_for_subscribers the sim thread starts once they are connected;
  // service requests made meanwhile wait for it.
  waiting_ = !wait_topics_.empty();
  const bool up = waitForSubscribers(wait_topics_, kWaitForSubscribersS);
  waiting_ = false;
  if (!up) return;                         // shut down meanwhile
  pollSubscribers(ros::WallTimerEvent());  // what is wanted from the first step, not 0.1 wall s later
  queue_->start();
  rig_->start();
  reconf_.start(pnh_, *rig_, p_, sf_,
                velocity_rate_);  // its first callback runs on the rig's thread: after start()
}

void DragNode::shutdown() {
  if (rig_) rig_->stop();
  services_.reset();
  if (queue_) queue_->stop();
}

// ---------------------------------------------------------------- RigOutput (sim thread)
void DragNode::intruder(const IntruderSample& s) {
  geometry_msgs::TwistStamped v = toTwist(s);
  geometry_msgs::PoseStamped p = toPose(s);
  geometry_msgs::WrenchStamped w = toWrench(s);
  v.header.frame_id = p.header.frame_id = w.header.frame_id = frames_.bed;
  geometry_msgs::TransformStamped t = intruderTransform(p, lx_);
  t.child_frame_id = frames_.intruder;
  queue_->push([this, v, p, w, t] {
    pub_vel_.publish(v);
    pub_pose_.publish(p);
    pub_wrench_.publish(w);
    tf_->sendTransform(t);
  });
}

void DragNode::stress(const StressWindow& win) {
  auto grid = boost::make_shared<StressGrid>(toStressGrid(win));
  auto surf = boost::make_shared<SurfaceStress>(toSurfaceStress(win));
  grid->header.frame_id = grid->intruder_frame ? frames_.intruder : frames_.bed;
  surf->header.frame_id = frames_.bed;
  const bool heat = want_stress_markers_, legend = want_stress_legend_;
  const std::string component = reconf_.stressComponent();
  queue_->push([this, grid, surf, heat, legend, component] {
    pub_grid_.publish(grid);
    pub_surface_.publish(surf);
    if (heat) pub_stress_markers_.publish(stressHeatMap(*grid, component));
    if (legend) pub_stress_legend_.publish(stressLegend(*grid, component));
  });
}

void DragNode::clock(double t) {
  if (!pub_clock_on_) return;
  rosgraph_msgs::Clock c;
  c.clock = simTime(t);
  queue_->push([this, c] { pub_clock_.publish(c); });
}

void DragNode::markers(const Engine& e, bool contacts) {
  vis_.snapshot(e, contacts);
  // built on the publish thread; the rig takes no new snapshot until then
  queue_->setMarkerJob([this] {
    pub_particles_.publish(vis_.buildMarkers());
    rig_->markerDelivered();
  });
}

void DragNode::log(RigLog level, const std::string& text) {
  switch (level) {
    case RigLog::Info:
      ROS_INFO("%s", text.c_str());
      break;
    case RigLog::Warn:
      ROS_WARN("%s", text.c_str());
      break;
    case RigLog::Error:
      ROS_ERROR("%s", text.c_str());
      break;
  }
}

// ---------------------------------------------------------------- callbacks
void DragNode::onForce(const std_msgs::Float64ConstPtr& m) {
  if (!rig_->command(DriveMode::Force, m->data))
    ROS_WARN_THROTTLE(1.0, "drag_force: %s; keeping the last valid command",
                      commandRefusal(DriveMode::Force, m->data, rig_->maxDragForce()).c_str());
}

void DragNode::onVelocity(const std_msgs::Float64ConstPtr& m) {
  if (!rig_->command(DriveMode::Velocity, m->data))
    ROS_WARN_THROTTLE(1.0, "drag_velocity: %s; keeping the last valid command",
                      commandRefusal(DriveMode::Velocity, m->data, rig_->maxDragVelocity()).c_str());
}

namespace {
bool reply(const RigReply& r, std_srvs::Trigger::Response& res) {
  res.success = r.ok;
  res.message = r.message;
  return true;
}
}  // namespace

bool DragNode::onPause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  return reply(rig_->pause(), res);
}

bool DragNode::onResume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  return reply(rig_->resume(), res);
}

void DragNode::pollSubscribers(const ros::WallTimerEvent&) {
  want_stress_markers_ = pub_stress_markers_.getNumSubscribers() > 0;
  want_stress_legend_ = pub_stress_legend_.getNumSubscribers() > 0;
  const bool heat = want_stress_markers_ || want_stress_legend_;
  rig_->setWants(pub_grid_.getNumSubscribers() + pub_surface_.getNumSubscribers() > 0 || heat,
                 pub_particles_.getNumSubscribers() > 0);
}

void DragNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& st) {
  const RigStats s = rig_->stats();
  if (!s.health_error.empty()) {
    st.summary(diagnostic_msgs::DiagnosticStatus::ERROR, s.health_error);
  } else if (s.watchdog_tripped) {
    st.summary(diagnostic_msgs::DiagnosticStatus::WARN, "command watchdog tripped: drag force 0");
  } else {
    const char* what = s.paused ? "paused" : "running";
    if (waiting_) what = "waiting for subscribers (~wait_for_subscribers)";
    st.summary(diagnostic_msgs::DiagnosticStatus::OK, what);
  }
  st.add("sim time [t0]", s.sim_time);
  st.add("step", s.step);
  st.add("dt [t0]", s.dt);
  st.add("real-time factor target", s.real_time_factor);
  st.add("real-time factor", s.rtf_measured);
  st.add("particle-steps per second", s.particle_steps_per_s);
  st.add("largest overlap now [d]", s.max_overlap);
  st.add("largest overlap seen [d]", s.max_overlap_seen);
  if (s.ledger) {
    st.add("energy residual [kn d^2]", s.energy_residual);
    st.add("energy relative residual", s.energy_relative_residual);
  } else {
    st.add("energy residual [kn d^2]", "ledger off (output.ledger)");
  }
  st.add("velocity rate [1/t0]", s.velocity_rate);
  st.add("mode", s.mode);
  st.add("command", s.command);
  st.add("paused", s.paused);
  st.add("watchdog tripped", s.watchdog_tripped);
  st.add("commands accepted", s.commands_accepted);
  st.add("commands rejected", s.commands_rejected);
  st.add("stress snapshots", s.stress_snapshots);
  st.add("stress messages", s.stress_messages);
  st.add("marker snapshots", s.marker_snapshots);
  st.add("resets", s.resets);
  st.add("advances", s.advances);
  st.add("advance running", s.advancing);
  st.add("advance commands applied", s.advance_commands);
  st.add("sync mode", p_.sync_mode);
  st.add("sync periods", s.sync_periods);
  st.add("sync timeouts", s.sync_timeouts);
  st.add("publish jobs dropped", queue_->dropped());
}

}  // namespace granular_drag
