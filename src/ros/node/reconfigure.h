// RigReconfigure: the node's run-time parameters through dynamic_reconfigure
// (cfg/Rig.cfg; README, "Run-time parameters").  Every change is checked
// against the node's parameter table (io/node_params.h: the same ranges and
// messages as at start-up; output.velocity_rate against the scene key table
// and 1/dt), logged as "old -> new", and handed to the rig between two steps
// (RigController::tune).  An invalid value is refused with a WARN naming the
// key, the value and the range, and the previous value is kept (and sent
// back to the client).
#pragma once

#include <dynamic_reconfigure/server.h>
#include <ros/node_handle.h>

#include <atomic>
#include <boost/thread/recursive_mutex.hpp>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "granular_drag/RigConfig.h"
#include "granular_drag/core/rig.h"
#include "granular_drag/io/node_params.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

class RigReconfigure {
 public:
  // p, scene: the values the node started with; velocity_rate: the intruder
  // samples per t0 in force (the scene's, or 1/~sync_period in sync mode),
  // which ~velocity_rate shows and a change of another setting keeps.  Call
  // after rig.start().
  void start(ros::NodeHandle& pnh, RigController& rig, const NodeParams& p, const SceneFile& scene,
             double velocity_rate);
  // The heat-map component now (any thread).
  std::string stressComponent() const;
  // cfg/Rig.cfg's names: the server keeps its copy of each under ~.
  static std::vector<std::string> paramNames();

 private:
  void onChange(RigConfig& c, uint32_t level);
  RigController* rig_ = nullptr;
  NodeParams p_;  // the values in force
  SceneFile sf_;  // for output.velocity_rate's check
  double velocity_rate_ = 0;
  mutable std::mutex mu_;
  boost::recursive_mutex server_mu_;  // what dynamic_reconfigure::Server takes
  std::unique_ptr<dynamic_reconfigure::Server<RigConfig>> server_;
};

}  // namespace granular_drag
