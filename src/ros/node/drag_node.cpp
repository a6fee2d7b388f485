#include "drag_node.h"

#include "granular_drag/io/checkpoint.h"
#include "granular_drag/io/output_rates.h"

#include <geometry_msgs/TransformStamped.h>
#include <rosgraph_msgs/Clock.h>
#include <visualization_msgs/Marker.h>
#include <visualization_msgs/MarkerArray.h>
#include <xmlrpcpp/XmlRpcException.h>

#include <boost/make_shared.hpp>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <future>
#include <limits>
#include <sstream>

#include "granular_drag/ros/ros_conversions.h"

namespace granular_drag {

namespace {

using SteadyClock = std::chrono::steady_clock;
constexpr double kFlushPeriod = 0.002;  // wall s between hand-overs to the publish thread (flushJobs)
double wallNow() {
  return std::chrono::duration<double>(SteadyClock::now().time_since_epoch()).count();
}

uint64_t everySteps(double rate, double dt) {
  if (rate <= 0) return 0;
  return std::max<uint64_t>(1, static_cast<uint64_t>(std::llround(1.0 / (rate * dt))));
}

// XmlRpc scalar -> the text setKey() parses.
std::string scalarText(XmlRpc::XmlRpcValue& v, const std::string& key) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean: return static_cast<bool>(v) ? "true" : "false";
    case XmlRpc::XmlRpcValue::TypeInt: return std::to_string(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble: {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", static_cast<double>(v));
      return buf;
    }
    case XmlRpc::XmlRpcValue::TypeString: return static_cast<std::string>(v);
    default:
      throw SceneError(key + " must be a scalar (number, boolean or string)");
  }
}

// ~scene/a/b -> "a.b"
void flatten(XmlRpc::XmlRpcValue& v, const std::string& prefix,
             std::vector<std::pair<std::string, std::string>>& out) {
  if (v.getType() == XmlRpc::XmlRpcValue::TypeStruct) {
    for (auto it = v.begin(); it != v.end(); ++it) {
      flatten(it->second, prefix.empty() ? it->first : prefix + "." + it->first, out);
    }
    return;
  }
  out.emplace_back(prefix, scalarText(v, prefix));
}

std::string info(const Engine& e, bool paused) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "sim_time: %.17g\nstep: %llu\ndt: %.17g\npaused: %s", e.time(),
                static_cast<unsigned long long>(e.stepCount()), e.dt(), paused ? "true" : "false");
  return buf;
}

std_msgs::ColorRGBA rgba(double r, double g, double b, double a = 1.0) {
  std_msgs::ColorRGBA c;
  c.r = static_cast<float>(r);
  c.g = static_cast<float>(g);
  c.b = static_cast<float>(b);
  c.a = static_cast<float>(a);
  return c;
}

// Sequential map for magnitudes, s in [0, 1]: dark blue -> cyan -> yellow -> red.
std_msgs::ColorRGBA sequential(double s) {
  s = std::clamp(s, 0.0, 1.0);
  if (s < 1.0 / 3) {
    double u = 3 * s;
    return rgba(0.1, 0.15 + 0.65 * u, 0.5 + 0.4 * u);
  }
  if (s < 2.0 / 3) {
    double u = 3 * s - 1;
    return rgba(0.1 + 0.85 * u, 0.8 + 0.15 * u, 0.9 - 0.8 * u);
  }
  double u = 3 * s - 2;
  return rgba(0.95, 0.95 - 0.8 * u, 0.1);
}

// Diverging map for signed values, s in [-1, 1]: blue -> white -> red.
std_msgs::ColorRGBA diverging(double s) {
  s = std::clamp(s, -1.0, 1.0);
  if (s >= 0) return rgba(1.0, 1.0 - s, 1.0 - s, 0.85);
  return rgba(1.0 + s, 1.0 + s, 1.0, 0.85);
}

geometry_msgs::Point point(double x, double y, double z = 0) {
  geometry_msgs::Point p;
  p.x = x;
  p.y = y;
  p.z = z;
  return p;
}

const std::vector<std::string> kStressComponents = {
    "contact_xx", "contact_xy", "contact_yx", "contact_yy", "kinetic_xx",
    "kinetic_xy", "kinetic_yx", "kinetic_yy", "pressure"};

// The chosen component of a grid, cell by cell.  pressure = (sxx + syy)/2 of
// the total (contact + kinetic) stress, compression positive.
std::vector<double> stressComponent(const StressGrid& g, const std::string& c) {
  if (c == "contact_xx") return g.contact_xx;
  if (c == "contact_xy") return g.contact_xy;
  if (c == "contact_yx") return g.contact_yx;
  if (c == "contact_yy") return g.contact_yy;
  if (c == "kinetic_xx") return g.kinetic_xx;
  if (c == "kinetic_xy") return g.kinetic_xy;
  if (c == "kinetic_yx") return g.kinetic_yx;
  if (c == "kinetic_yy") return g.kinetic_yy;
  std::vector<double> p(g.contact_xx.size(), 0.0);
  for (size_t k = 0; k < p.size(); ++k) {
    p[k] = 0.5 * (g.contact_xx[k] + g.contact_yy[k] + g.kinetic_xx[k] + g.kinetic_yy[k]);
  }
  return p;
}

visualization_msgs::Marker stressHeatMap(const StressGrid& g, const std::string& component) {
  visualization_msgs::Marker m;
  m.header = g.header;
  m.ns = "stress_" + component;
  m.id = 0;
  m.type = visualization_msgs::Marker::CUBE_LIST;
  m.action = visualization_msgs::Marker::ADD;
  m.pose.orientation.w = 1.0;
  m.scale.x = g.cell_size;
  m.scale.y = g.cell_size;
  m.scale.z = 0.05;
  const std::vector<double> v = stressComponent(g, component);
  double vmax = 0;
  for (double x : v) vmax = std::max(vmax, std::fabs(x));
  if (vmax <= 0) vmax = 1;
  m.points.reserve(v.size());
  m.colors.reserve(v.size());
  for (uint32_t iy = 0; iy < g.ny; ++iy) {
    for (uint32_t ix = 0; ix < g.nx; ++ix) {
      const size_t k = static_cast<size_t>(iy) * g.nx + ix;
      if (k >= v.size()) break;
      m.points.push_back(point(g.origin_x + (ix + 0.5) * g.cell_size,
                               g.origin_y + (iy + 0.5) * g.cell_size, -0.6));
      m.colors.push_back(diverging(v[k] / vmax));
    }
  }
  return m;
}

}  // namespace

// What the sim thread copies for one particles MarkerArray.  One buffer,
// reused: the sim thread fills it only while no marker job is pending or
// being sent (marker_in_flight_ false), the publish thread reads it while the
// job runs.
struct MarkerSnapshot {
  double time = 0, Lx = 0, Ly = 0;
  std::vector<float> x, y, vx, vy, radius, pressure;
  std::vector<uint8_t> species;
  bool by_pressure = false;
};

// ---------------------------------------------------------------- the sink
// Runs in the sim thread: copies the finished messages into publish jobs.
class DragNode::Sink {
 public:
  explicit Sink(DragNode& n) : n_(n) {}
  void intruder(const IntruderSample& is) {
    const geometry_msgs::TwistStamped v = toTwist(is);
    const geometry_msgs::PoseStamped p = toPose(is);
    const geometry_msgs::WrenchStamped w = toWrench(is);
    const double Lx = lx_;
    DragNode& n = n_;
    n_.pushJob([&n, v, p, w, Lx] {
      n.pub_vel_.publish(v);
      n.pub_pose_.publish(p);
      n.pub_wrench_.publish(w);
      geometry_msgs::TransformStamped t;
      t.header = p.header;
      t.child_frame_id = topics::kIntruderFrame;
      // The pose is unwrapped (distance travelled); the frame sits on the
      // intruder as drawn in the periodic bed.
      t.transform.translation.x = p.pose.position.x - Lx * std::floor(p.pose.position.x / Lx + 0.5);
      t.transform.translation.y = p.pose.position.y;
      t.transform.rotation.w = 1.0;
      n.tf_->sendTransform(t);
    });
  }
  void stress(const StressWindow& win) {
    ++n_.stress_messages_;
    auto grid = boost::make_shared<StressGrid>(toStressGrid(win));
    auto surf = boost::make_shared<SurfaceStress>(toSurfaceStress(win));
    DragNode& n = n_;
    const bool heat = n_.want_stress_markers_;
    const std::string comp = n_.p_.stress_marker_component;
    n_.pushJob([&n, grid, surf, heat, comp] {
      n.pub_grid_.publish(grid);
      n.pub_surface_.publish(surf);
      if (heat) n.pub_stress_markers_.publish(stressHeatMap(*grid, comp));
    });
  }
  double lx_ = 1.0;

 private:
  DragNode& n_;
};

// ---------------------------------------------------------------- setup
DragNode::DragNode(ros::NodeHandle nh, ros::NodeHandle pnh) : nh_(nh), pnh_(pnh) {}

DragNode::~DragNode() { shutdown(); }

bool DragNode::readScene(SceneFile& sf) {
  std::string where = "~scene";
  try {
    XmlRpc::XmlRpcValue v;
    if (!pnh_.getParam("scene", v)) {
      ROS_WARN("no ~scene parameters: running the built-in default scene");
    } else {
      if (v.getType() != XmlRpc::XmlRpcValue::TypeStruct) {
        throw SceneError("~scene must be a mapping of keys (load a scene file with <rosparam ns=\"scene\">)");
      }
      std::vector<std::pair<std::string, std::string>> kv;
      flatten(v, "", kv);
      for (auto& [key, text] : kv) {
        where = "~scene/" + key;
        std::replace(where.begin(), where.end(), '.', '/');
        setKey(sf, key, text);
        scene_overrides_.push_back(key + "=" + text);
      }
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

void DragNode::readParams() {
  pnh_.param("real_time_factor", p_.real_time_factor, p_.real_time_factor);
  pnh_.param("clock_rate", p_.clock_rate, p_.clock_rate);
  pnh_.param("clock_max_wall_rate", p_.clock_max_wall_rate, p_.clock_max_wall_rate);
  pnh_.param("marker_max_wall_rate", p_.marker_max_wall_rate, p_.marker_max_wall_rate);
  pnh_.param("marker_rate", p_.marker_rate, p_.marker_rate);
  pnh_.param("marker_color", p_.marker_color, p_.marker_color);
  pnh_.param("stress_marker_component", p_.stress_marker_component, p_.stress_marker_component);
  pnh_.param("command_timeout", p_.command_timeout, p_.command_timeout);
  pnh_.param("max_drag_force", p_.max_drag_force, p_.max_drag_force);
  pnh_.param("max_drag_velocity", p_.max_drag_velocity, p_.max_drag_velocity);
  pnh_.param("diagnostic_period", p_.diagnostic_period, p_.diagnostic_period);
  pnh_.param("start_paused", p_.start_paused, p_.start_paused);
  pnh_.param("publish_queue", p_.publish_queue, p_.publish_queue);
  ros::param::param("/use_sim_time", use_sim_time_, false);
}

bool DragNode::init() {
  readParams();
  auto bad = [](const std::string& name, double v, const std::string& range) {
    ROS_FATAL("invalid parameter ~%s = %g: valid %s", name.c_str(), v, range.c_str());
    return false;
  };
  if (!(p_.real_time_factor >= 0) || !std::isfinite(p_.real_time_factor) || p_.real_time_factor > 1e6)
    return bad("real_time_factor", p_.real_time_factor, "0 (as fast as possible) or (0, 1e6]");
  if (!(p_.clock_rate > 0) || p_.clock_rate > 1e6) return bad("clock_rate", p_.clock_rate, "(0, 1e6]");
  if (!(p_.clock_max_wall_rate > 0) || p_.clock_max_wall_rate > 1e6)
    return bad("clock_max_wall_rate", p_.clock_max_wall_rate, "(0, 1e6]");
  if (!(p_.marker_max_wall_rate > 0) || p_.marker_max_wall_rate > 1e3)
    return bad("marker_max_wall_rate", p_.marker_max_wall_rate, "(0, 1e3]");
  if (!(p_.marker_rate > 0) || p_.marker_rate > 1e3) return bad("marker_rate", p_.marker_rate, "(0, 1e3]");
  if (!(p_.command_timeout >= 0) || !std::isfinite(p_.command_timeout))
    return bad("command_timeout", p_.command_timeout, "0 (off) or > 0");
  if (!(p_.max_drag_force > 0) || p_.max_drag_force > 10)
    return bad("max_drag_force", p_.max_drag_force, "(0, 10] (the scene's drag_force range)");
  if (!(p_.max_drag_velocity > 0) || p_.max_drag_velocity > 10)
    return bad("max_drag_velocity", p_.max_drag_velocity, "(0, 10] (the scene's drive.velocity range)");
  if (!(p_.diagnostic_period > 0)) return bad("diagnostic_period", p_.diagnostic_period, "> 0");
  if (p_.publish_queue < 10) return bad("publish_queue", p_.publish_queue, ">= 10");
  if (p_.marker_color != "speed" && p_.marker_color != "pressure") {
    ROS_FATAL("invalid parameter ~marker_color = '%s': valid speed, pressure", p_.marker_color.c_str());
    return false;
  }
  if (std::find(kStressComponents.begin(), kStressComponents.end(), p_.stress_marker_component) ==
      kStressComponents.end()) {
    ROS_FATAL("invalid parameter ~stress_marker_component = '%s': valid contact_xx, contact_xy, "
              "contact_yx, contact_yy, kinetic_xx, kinetic_xy, kinetic_yx, kinetic_yy, pressure",
              p_.stress_marker_component.c_str());
    return false;
  }

  if (!readScene(sf_)) return false;
  pnh_.param("checkpoint_path", checkpoint_path_, std::string("granular_drag.ckpt"));
  std::string resume_from;
  pnh_.param("resume_from", resume_from, std::string());
  try {
    const double t0 = wallNow();
    if (!resume_from.empty()) {
      // the one resume policy (io/checkpoint.h): the ~scene keys are
      // overrides over the checkpoint's scene
      Resumed r = resumeRun(resume_from, scene_overrides_);
      sf_ = std::move(r.scene);
      engine_ = std::move(r.engine);
      ROS_INFO("resumed from checkpoint %s at sim time %.6g (step %llu)", resume_from.c_str(), engine_->time(),
               static_cast<unsigned long long>(engine_->stepCount()));
    } else {
      engine_ = std::make_unique<Engine>(sf_.scene);
      ROS_INFO("packing of %d grains ready in %.2f s (phi %.4f, dt %.6g t0)", engine_->state().n_grains,
               wallNow() - t0, engine_->achievedPhi(), engine_->dt());
    }
  } catch (const SceneError& e) {
    ROS_FATAL("invalid scene: %s", e.what());
    return false;
  } catch (const CheckpointError& e) {
    ROS_FATAL("invalid parameter ~resume_from = '%s': %s", resume_from.c_str(), e.what());
    return false;
  }
  engine_->enableLedger(sf_.run.ledger);
  const double dt = engine_->dt();
  scheduler_ = std::make_unique<Scheduler>(
      *engine_, outputRates(sf_.run), ExtraStops{everySteps(p_.clock_rate, dt), everySteps(p_.marker_rate, dt), 0});
  sink_ = std::make_unique<Sink>(*this);
  sink_->lx_ = engine_->state().Lx;
  scene_yaml_ = dumpSceneYaml(sf_);

  last_cmd_time_ = engine_->time();
  paused_ = p_.start_paused;

  // What a client needs to interpret times and steps.
  pnh_.setParam("dt", dt);
  pnh_.setParam("box/Lx", engine_->state().Lx);
  pnh_.setParam("box/Ly", engine_->state().Ly);
  pnh_.setParam("n_particles", engine_->state().size());

  advertise();
  updateStats(wallNow());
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
  if (use_sim_time_) pub_clock_ = nh_.advertise<rosgraph_msgs::Clock>("/clock", 10);
  tf_ = std::make_unique<tf2_ros::TransformBroadcaster>();
  pub_scene_.publish(toSceneMsg(scene_yaml_));

  sub_force_ = nh_.subscribe("drag_force", 10, &DragNode::onForce, this);
  sub_velocity_ = nh_.subscribe("drag_velocity", 10, &DragNode::onVelocity, this);
  srv_pause_ = nh_.advertiseService("pause", &DragNode::onPause, this);
  srv_resume_ = nh_.advertiseService("resume", &DragNode::onResume, this);
  srv_reset_ = nh_.advertiseService("reset", &DragNode::onReset, this);
  srv_step_ = nh_.advertiseService("step", &DragNode::onStep, this);
  srv_save_ = nh_.advertiseService("save_checkpoint", &DragNode::onSaveCheckpoint, this);

  updater_ = std::make_unique<diagnostic_updater::Updater>(nh_, pnh_);
  updater_->setHardwareID("granular_drag");
  updater_->add("rig", this, &DragNode::diagnose);
  // Wall timers: with /use_sim_time the sim clock may run at any rate or stop.
  poll_timer_ = nh_.createWallTimer(ros::WallDuration(0.1), &DragNode::pollSubscribers, this);
  diag_timer_ = nh_.createWallTimer(ros::WallDuration(p_.diagnostic_period),
                                    [this](const ros::WallTimerEvent&) { updater_->force_update(); });
}

void DragNode::start() {
  stop_ = false;
  pub_thread_ = std::thread(&DragNode::publishLoop, this);
  sim_thread_ = std::thread(&DragNode::simLoop, this);
}

void DragNode::shutdown() {
  stop_ = true;
  req_cv_.notify_all();
  pub_cv_.notify_all();
  if (sim_thread_.joinable()) sim_thread_.join();
  if (pub_thread_.joinable()) pub_thread_.join();
}

// ---------------------------------------------------------------- sim thread
void DragNode::simLoop() {
  publishClock();
  flushJobs(wallNow());
  pace_wall0_ = wallNow();
  pace_sim0_ = engine_->time();
  while (!stop_) {
    {
      std::unique_lock<std::mutex> lk(req_mu_);
      while (!requests_.empty()) {
        auto fn = std::move(requests_.front());
        requests_.pop_front();
        lk.unlock();
        fn();
        flushJobs(wallNow());  // what the request published (e.g. /clock after reset)
        lk.lock();
      }
      if (paused_) {
        req_cv_.wait_for(lk, std::chrono::milliseconds(100),
                         [this] { return stop_ || !requests_.empty(); });
        lk.unlock();
        applyPending();
        updateStats(wallNow());
        continue;
      }
    }
    applyPending();
    runSteps(32, true);
  }
}

void DragNode::applyPending() {
  Engine& e = *engine_;
  {
    std::lock_guard<std::mutex> lk(cmd_mu_);
    if (cmd_pending_) {
      cmd_pending_ = false;
      if (cmd_mode_ == DriveMode::Force) {
        e.command(DriveMode::Force, cmd_value_);
      } else {
        e.command(DriveMode::Velocity, cmd_value_);
      }
      last_cmd_time_ = e.time();
      if (watchdog_tripped_) ROS_INFO("command received: watchdog re-armed");
      watchdog_tripped_ = false;
    }
  }
  if (p_.command_timeout > 0 && !watchdog_tripped_ && e.time() - last_cmd_time_ > p_.command_timeout) {
    watchdog_tripped_ = true;
    e.command(DriveMode::Force, 0.0);
    ROS_WARN("no drag command for %.3g t0 (~command_timeout): drag force set to 0", p_.command_timeout);
  }
}

// Advances n steps in chunks that end on every observation, clock tick and
// marker snapshot.  paced: hold to ~real_time_factor.
void DragNode::runSteps(uint64_t n, bool paced) {
  Engine& e = *engine_;
  while (n > 0 && !stop_) {
    // a display draws a few tens of frames a second: snapshots closer than
    // 1/marker_max_wall_rate of wall time are skipped (as fast as possible,
    // marker_rate alone would ask for thousands a second)
    const double chunk_wall = wallNow();
    Wants wants;
    wants.stress = want_stress_;
    wants.markers = want_markers_ && !marker_in_flight_ && chunk_wall - last_marker_wall_ >= 1.0 / p_.marker_max_wall_rate;
    wants.marker_contacts = wants.markers && p_.marker_color == "pressure";
    StopEvents ev;
    try {
      ev = scheduler_->advance(e, wants, n);
    } catch (const HealthError& err) {
      // The engine stopped itself: pause, report ERROR on /diagnostics, keep
      // serving the interface (reset clears it).  Nothing of this step is
      // published.
      ROS_ERROR("%s; the rig is paused (call reset to start afresh)", err.what());
      paused_ = true;
      {
        std::lock_guard<std::mutex> lk(stats_mu_);
        health_error_ = err.what();
      }
      updateStats(wallNow());
      flushJobs(wallNow());
      return;
    }
    n -= ev.steps;
    if (ev.intruder) sink_->intruder(scheduler_->intruderSample());
    if (ev.stress) sink_->stress(scheduler_->stressWindow());
    const double now = wallNow();  // one reading for the tick, the stats and the pacing
    if (ev.clock) publishClockTick(now);
    if (ev.marker) {
      const bool pressure = wants.marker_contacts;
      if (pressure) ++pressure_records_;
      last_marker_wall_ = chunk_wall;
      snapshotMarkers(pressure);
    }
    applyPending();  // watchdog
    updateStats(now);
    if (paced && p_.real_time_factor > 0) {
      const double target = pace_wall0_ + (e.time() - pace_sim0_) / p_.real_time_factor;
      if (target > now) {
        flushJobs(now);  // nothing waits while the sim sleeps
        std::this_thread::sleep_for(std::chrono::duration<double>(target - now));
        continue;
      } else if (now - target > 0.5) {  // cannot keep up: do not burst to catch up
        pace_wall0_ = now;
        pace_sim0_ = e.time();
      }
    }
    if (now - last_flush_wall_ >= kFlushPeriod) flushJobs(now);
  }
  flushJobs(wallNow());
}

// The timed /clock tick.  As fast as possible (real_time_factor 0) the
// default scene advances ~1000 t0 a wall second, i.e. ~10^4 ticks a second
// at clock_rate 10/t0: more than any sim-time consumer can use, and each
// tick goes to every node with /use_sim_time.  Like Gazebo's
// pub_clock_frequency, ticks closer than 1/clock_max_wall_rate of wall time
// are left out (time still advances: the next tick carries it).  At
// real_time_factor 1 and the defaults (10 ticks a second) the cap never
// acts.  Pause, single steps and resets always publish.
void DragNode::publishClockTick(double now) {
  if (now - last_clock_wall_ < 1.0 / p_.clock_max_wall_rate) return;
  last_clock_wall_ = now;
  publishClock();
}

void DragNode::publishClock() {
  if (!use_sim_time_) return;
  rosgraph_msgs::Clock c;
  c.clock = simTime(engine_->time());
  pushJob([this, c] { pub_clock_.publish(c); });
}

void DragNode::snapshotMarkers(bool have_contacts) {
  const Engine& e = *engine_;
  const State& s = e.state();
  if (!marker_snap_) marker_snap_ = std::make_unique<MarkerSnapshot>();
  MarkerSnapshot* snap = marker_snap_.get();
  snap->time = e.time();
  snap->Lx = s.Lx;
  snap->Ly = s.Ly;
  const int n = s.size();
  // assign() into the kept vectors: no allocation after the first snapshot
  snap->x.assign(s.x.begin(), s.x.end());
  snap->y.assign(s.y.begin(), s.y.end());
  snap->vx.assign(s.vx.begin(), s.vx.end());
  snap->vy.assign(s.vy.begin(), s.vy.end());
  snap->radius.assign(s.radius.begin(), s.radius.end());
  snap->species.assign(s.species.begin(), s.species.end());
  snap->by_pressure = have_contacts;
  if (have_contacts) {
    // Contact pressure of a grain: sum of its contact force magnitudes per
    // unit perimeter [kn].
    snap->pressure.assign(n, 0.0f);
    for (const ContactRecord& c : e.contacts()) {
      const float f = static_cast<float>(std::hypot(c.fx, c.fy));
      if (c.i >= 0 && c.i < n) snap->pressure[c.i] += f;
      if (c.j >= 0 && c.j < n) snap->pressure[c.j] += f;
    }
    for (int i = 0; i < n; ++i) {
      snap->pressure[i] /= static_cast<float>(2.0 * M_PI * std::max(1e-9f, snap->radius[i]));
    }
  }
  ++marker_snapshots_;
  marker_in_flight_ = true;
  // The marker job has its own slot (never dropped by the FIFO, at most one
  // pending: a slow rviz makes the sim skip snapshots, not queue them).  The
  // MarkerArray is built on the publish thread.
  setMarkerJob([this, snap] {
    buildParticleMarkers(*snap, marker_arr_);
    pub_particles_.publish(marker_arr_);
    marker_in_flight_ = false;
  });
}

// Publish thread: fills `arr` in place from a snapshot (the message and its
// point/colour vectors are kept between snapshots, so a steady stream
// allocates nothing).
void DragNode::buildParticleMarkers(const MarkerSnapshot& snap, visualization_msgs::MarkerArray& arr) {
  const double arrow_scale = 20.0;  // d per (d/t0)
  const ros::Time stamp = simTime(snap.time);
  const int n = static_cast<int>(snap.x.size());
  const size_t count = n > 0 ? 5 : 3;
  arr.markers.resize(count);
  auto base = [&](size_t slot, const char* ns, int type) -> visualization_msgs::Marker& {
    visualization_msgs::Marker& m = arr.markers[slot];
    m.header.stamp = stamp;
    m.header.frame_id = topics::kBedFrame;
    m.ns = ns;
    m.id = static_cast<int>(slot);
    m.type = type;
    m.action = visualization_msgs::Marker::ADD;
    m.pose = geometry_msgs::Pose();
    m.pose.orientation.w = 1.0;
    m.scale = geometry_msgs::Vector3();
    m.color = std_msgs::ColorRGBA();
    m.points.clear();
    m.colors.clear();
    return m;
  };
  // colour scale over the grains of this snapshot
  marker_val_.assign(n, 0.0f);
  float vmax = 0;
  for (int i = 0; i < n; ++i) {
    if (snap.species[i] > kLarge) continue;
    marker_val_[i] = snap.by_pressure ? snap.pressure[i] : std::hypot(snap.vx[i], snap.vy[i]);
    vmax = std::max(vmax, marker_val_[i]);
  }
  if (vmax <= 0) vmax = 1;
  visualization_msgs::Marker* cls[2] = {&base(0, "grains_small", visualization_msgs::Marker::SPHERE_LIST),
                                        &base(1, "grains_large", visualization_msgs::Marker::SPHERE_LIST)};
  visualization_msgs::Marker& walls = base(2, "walls", visualization_msgs::Marker::SPHERE_LIST);
  walls.color = rgba(0.45, 0.45, 0.5);
  for (int i = 0; i < n; ++i) {
    const uint8_t sp = snap.species[i];
    const double d = 2.0 * snap.radius[i];
    if (sp <= kLarge) {
      auto& m = *cls[sp];
      m.scale.x = m.scale.y = d;
      m.scale.z = 0.3 * d;
      m.points.push_back(point(snap.x[i], snap.y[i]));
      m.colors.push_back(sequential(marker_val_[i] / vmax));
    } else if (sp == kWall) {
      walls.scale.x = walls.scale.y = d;
      walls.scale.z = 0.3 * d;
      walls.points.push_back(point(snap.x[i], snap.y[i]));
    }
  }
  for (auto* m : cls) {
    if (m->points.empty()) m->action = visualization_msgs::Marker::DELETE;
  }
  if (n > 0) {
    visualization_msgs::Marker& in = base(3, "intruder", visualization_msgs::Marker::CYLINDER);
    in.pose.position = point(snap.x[0], snap.y[0]);
    in.scale.x = in.scale.y = 2.0 * snap.radius[0];
    in.scale.z = 0.4;
    in.color = rgba(0.95, 0.55, 0.1);
    visualization_msgs::Marker& v = base(4, "intruder_velocity", visualization_msgs::Marker::ARROW);
    v.points.push_back(point(snap.x[0], snap.y[0], 0.5));
    v.points.push_back(point(snap.x[0] + arrow_scale * snap.vx[0], snap.y[0] + arrow_scale * snap.vy[0], 0.5));
    v.scale.x = 0.3;  // shaft diameter
    v.scale.y = 0.6;  // head diameter
    v.scale.z = 0.8;  // head length
    v.color = rgba(0.9, 0.1, 0.9);
  }
}

void DragNode::updateStats(double now) {
  if (now - stats_wall_ < 0.5 && stats_wall_ > 0) return;
  const Engine& e = *engine_;
  RigStats st;
  st.sim_time = e.time();
  st.dt = e.dt();
  st.step = e.stepCount();
  const double dw = now - stats_wall_;
  if (stats_wall_ > 0 && dw > 0) {
    st.rtf_measured = (e.time() - stats_sim_) / dw;
    st.particle_steps_per_s =
        static_cast<double>(e.stepCount() - stats_steps_) * e.state().n_grains / dw;
  }
  st.max_overlap = e.currentMaxOverlap();
  st.max_overlap_seen = e.maxOverlapSeen();
  st.ledger = e.ledgerEnabled();
  if (st.ledger) {
    const EnergyLedger L = e.energy();
    st.energy_residual = L.residual();
    st.energy_relative_residual = L.relativeResidual();
  }
  st.mode = toString(e.driveMode());
  st.command = e.driveMode() == DriveMode::Velocity ? e.driveVelocity() : e.dragForce();
  st.paused = paused_;
  st.watchdog_tripped = watchdog_tripped_;
  st.stress_snapshots = scheduler_->stressSnapshots();
  st.stress_messages = stress_messages_;
  st.marker_snapshots = marker_snapshots_;
  st.pressure_records = pressure_records_;
  st.resets = resets_;
  stats_wall_ = now;
  stats_sim_ = e.time();
  stats_steps_ = e.stepCount();
  std::lock_guard<std::mutex> lk(stats_mu_);
  // keep the last measured rates while paused (no interval to measure)
  if (st.paused) {
    st.rtf_measured = 0;
    st.particle_steps_per_s = 0;
  }
  stats_ = st;
}

// ---------------------------------------------------------------- publish thread
// The sim thread collects its jobs in batch_ (its own, no lock) and hands
// them over in one go (flushJobs): after at most kFlushPeriod of wall time,
// before it sleeps to hold the real-time factor, and at the end of every
// stretch of steps or request.  One wake-up of the publish thread per batch
// instead of one per message: at real_time_factor 0 the default scene makes
// ~4000 /clock and intruder messages a wall second, and a wake-up (two
// context switches when the node shares a core) cost more than the message.
// Stamps and order are unchanged; delivery is at most kFlushPeriod later.
void DragNode::pushJob(std::function<void()> job) { batch_.push_back(std::move(job)); }

void DragNode::setMarkerJob(std::function<void()> job) {
  std::lock_guard<std::mutex> lk(pub_mu_);
  marker_job_ = std::move(job);  // sent with the next flush
}

void DragNode::flushJobs(double now) {
  last_flush_wall_ = now;
  bool wake = false;
  {
    std::lock_guard<std::mutex> lk(pub_mu_);
    for (auto& job : batch_) {
      if (static_cast<int>(jobs_.size()) >= p_.publish_queue) {
        jobs_.pop_front();
        ++dropped_;
      }
      jobs_.push_back(std::move(job));
    }
    wake = !jobs_.empty() || static_cast<bool>(marker_job_);
  }
  batch_.clear();
  if (wake) pub_cv_.notify_one();
}

void DragNode::publishLoop() {
  std::deque<std::function<void()>> todo;
  std::function<void()> marker;
  std::unique_lock<std::mutex> lk(pub_mu_);
  while (!stop_) {
    pub_cv_.wait(lk, [this] { return stop_ || !jobs_.empty() || marker_job_; });
    while ((!jobs_.empty() || marker_job_) && !stop_) {
      // everything queued so far, FIFO first, then the marker slot
      todo.swap(jobs_);
      marker = std::move(marker_job_);
      marker_job_ = nullptr;
      lk.unlock();
      for (auto& job : todo) {
        if (stop_) break;
        job();
      }
      todo.clear();
      if (marker && !stop_) marker();
      marker = nullptr;
      lk.lock();
    }
  }
}

// ---------------------------------------------------------------- callbacks
void DragNode::onForce(const std_msgs::Float64ConstPtr& m) {
  const double f = m->data;
  if (!std::isfinite(f) || std::fabs(f) > p_.max_drag_force) {
    ++rejected_;
    ROS_WARN_THROTTLE(1.0, "drag_force %g rejected: valid finite values in [-%g, %g] kn d; keeping the last valid command",
                      f, p_.max_drag_force, p_.max_drag_force);
    return;
  }
  ++accepted_;
  std::lock_guard<std::mutex> lk(cmd_mu_);
  cmd_pending_ = true;
  cmd_mode_ = DriveMode::Force;
  cmd_value_ = f;
}

void DragNode::onVelocity(const std_msgs::Float64ConstPtr& m) {
  const double v = m->data;
  if (!std::isfinite(v) || std::fabs(v) > p_.max_drag_velocity) {
    ++rejected_;
    ROS_WARN_THROTTLE(1.0, "drag_velocity %g rejected: valid finite values in [-%g, %g] d/t0; keeping the last valid command",
                      v, p_.max_drag_velocity, p_.max_drag_velocity);
    return;
  }
  ++accepted_;
  std::lock_guard<std::mutex> lk(cmd_mu_);
  cmd_pending_ = true;
  cmd_mode_ = DriveMode::Velocity;
  cmd_value_ = v;
}

std::string DragNode::runOnSim(std::function<std::string()> fn) {
  auto prom = std::make_shared<std::promise<std::string>>();
  auto fut = prom->get_future();
  {
    std::lock_guard<std::mutex> lk(req_mu_);
    requests_.push_back([fn, prom] { prom->set_value(fn()); });
  }
  req_cv_.notify_all();
  while (fut.wait_for(std::chrono::milliseconds(100)) != std::future_status::ready) {
    if (stop_ || !ros::ok()) return "node shutting down";
  }
  return fut.get();
}

bool DragNode::onPause(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.message = runOnSim([this] {
    paused_ = true;
    publishClock();
    stats_wall_ = 0;
    updateStats(wallNow());
    return info(*engine_, true);
  });
  res.success = true;
  return true;
}

bool DragNode::onResume(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  res.message = runOnSim([this] {
    paused_ = false;
    pace_wall0_ = wallNow();
    pace_sim0_ = engine_->time();
    stats_wall_ = 0;
    updateStats(wallNow());
    return info(*engine_, false);
  });
  res.success = true;
  return true;
}

// Saves the full state between two steps (the sim thread runs it), to
// ~checkpoint_path (read at each call); resume with ~resume_from.
bool DragNode::onSaveCheckpoint(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  std::string path = checkpoint_path_;
  pnh_.getParam("checkpoint_path", path);
  bool ok = true;
  res.message = runOnSim([this, path, &ok] {
    try {
      saveCheckpoint(*engine_, scene_yaml_, path);
    } catch (const std::exception& e) {
      ok = false;
      return std::string("checkpoint failed: ") + e.what();
    }
    char buf[64];
    std::snprintf(buf, sizeof buf, " at sim time %.9g (step %llu)", engine_->time(),
                  static_cast<unsigned long long>(engine_->stepCount()));
    return "saved " + path + buf;
  });
  res.success = ok;
  return true;
}

bool DragNode::onReset(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  int seed_param = -1;
  uint64_t seed = sf_.scene.seed;
  if (pnh_.getParam("reset_seed", seed_param) && seed_param >= 0) seed = static_cast<uint64_t>(seed_param);
  bool ok = true;
  res.message = runOnSim([this, seed, &ok] {
    const double t_before = engine_->time();
    try {
      engine_->reset(seed);
    } catch (const SceneError& e) {
      ok = false;
      return std::string("reset failed: ") + e.what();
    }
    if (engine_->ledgerEnabled()) {  // restart the ledger from the new packing's energy
      engine_->enableLedger(false);
      engine_->enableLedger(true);
    }
    scheduler_->restart(*engine_);
    {
      std::lock_guard<std::mutex> lk(stats_mu_);
      health_error_.clear();  // a reset clears a health stop
    }
    ++resets_;
    last_cmd_time_ = engine_->time();
    pace_wall0_ = wallNow();
    pace_sim0_ = engine_->time();
    publishClock();
    stats_wall_ = 0;
    updateStats(wallNow());
    ROS_INFO("reset: new packing from seed %llu at sim time %.6g (time before %.6g)",
             static_cast<unsigned long long>(seed), engine_->time(), t_before);
    char buf[64];
    std::snprintf(buf, sizeof buf, "\nseed: %llu", static_cast<unsigned long long>(seed));
    return info(*engine_, paused_) + buf;
  });
  res.success = ok;
  return true;
}

bool DragNode::onStep(std_srvs::Trigger::Request&, std_srvs::Trigger::Response& res) {
  int k = 1;
  pnh_.getParam("step_count", k);
  if (k < 1) {
    res.success = false;
    res.message = "~step_count = " + std::to_string(k) + " is out of range: valid >= 1";
    return true;
  }
  bool ok = true;
  res.message = runOnSim([this, k, &ok] {
    if (!paused_) {
      ok = false;
      return std::string("not paused: call pause first\n") + info(*engine_, false);
    }
    applyPending();
    runSteps(static_cast<uint64_t>(k), false);
    publishClock();
    stats_wall_ = 0;
    updateStats(wallNow());
    return info(*engine_, true);
  });
  res.success = ok;
  return true;
}

void DragNode::pollSubscribers(const ros::WallTimerEvent&) {
  want_stress_ = pub_grid_.getNumSubscribers() + pub_surface_.getNumSubscribers() +
                     pub_stress_markers_.getNumSubscribers() > 0;
  want_stress_markers_ = pub_stress_markers_.getNumSubscribers() > 0;
  want_markers_ = pub_particles_.getNumSubscribers() > 0;
}

void DragNode::diagnose(diagnostic_updater::DiagnosticStatusWrapper& st) {
  RigStats s;
  {
    std::lock_guard<std::mutex> lk(stats_mu_);
    s = stats_;
  }
  std::string health;
  {
    std::lock_guard<std::mutex> lk(stats_mu_);
    health = health_error_;
  }
  if (!health.empty()) {
    st.summary(diagnostic_msgs::DiagnosticStatus::ERROR, health);
  } else if (s.watchdog_tripped) {
    st.summary(diagnostic_msgs::DiagnosticStatus::WARN, "command watchdog tripped: drag force 0");
  } else {
    st.summary(diagnostic_msgs::DiagnosticStatus::OK, s.paused ? "paused" : "running");
  }
  st.add("sim time [t0]", s.sim_time);
  st.add("step", s.step);
  st.add("dt [t0]", s.dt);
  st.add("real-time factor target", p_.real_time_factor);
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
  st.add("mode", s.mode);
  st.add("command", s.command);
  st.add("paused", s.paused);
  st.add("watchdog tripped", s.watchdog_tripped);
  st.add("commands accepted", accepted_.load());
  st.add("commands rejected", rejected_.load());
  st.add("stress snapshots", s.stress_snapshots);
  st.add("stress messages", s.stress_messages);
  st.add("marker snapshots", s.marker_snapshots);
  st.add("resets", s.resets);
  st.add("publish jobs dropped", dropped_.load());
}

}  // namespace granular_drag
