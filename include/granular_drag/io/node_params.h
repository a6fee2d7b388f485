// The node's own parameters (private, ~name), declared once as data: name,
// type, units, default, range and help.  The node reads and checks them from
// this table (src/ros/node/drag_node.cpp), its error messages come from it,
// and the README's parameter rows are checked against markdownRows() by a
// unit test.  No ROS include: the table is plain data (the scene's own keys
// are io/scene_file.h's table).
#pragma once

#include <string>
#include <vector>

#include "granular_drag/core/rig.h"

namespace granular_drag {

// The parameters the rig has too take their defaults from core's
// RigSettings (written there once).
struct NodeParams {
  double real_time_factor = RigSettings{}.real_time_factor;  // sim t0 per wall second; 0: as fast as possible
  double clock_rate = RigSettings{}.clock_rate;              // /clock messages per t0 of sim time
  double clock_max_wall_rate =
      RigSettings{}.clock_max_wall_rate;           // timed /clock per wall second at most [Hz]
  double marker_rate = RigSettings{}.marker_rate;  // particles MarkerArray per t0 of sim time
  double marker_max_wall_rate =
      RigSettings{}.marker_max_wall_rate;                  // particles snapshots per wall s at most [Hz]
  std::string marker_color = "speed";                      // speed | pressure
  std::string stress_marker_component = "pressure";        // contact_xx .. kinetic_yy | pressure
  double command_timeout = RigSettings{}.command_timeout;  // t0 without a valid command -> force 0; 0: off
  double max_drag_force = RigSettings{}.max_drag_force;    // |drag_force| accepted [kn d]; drag_force's range
  double max_drag_velocity =
      RigSettings{}.max_drag_velocity;  // |drag_velocity| [d/t0]; drive.velocity's range
  bool start_paused = RigSettings{}.start_paused;
  double diagnostic_period = 1.0;  // wall seconds between /diagnostics
  int publish_queue = 2000;        // jobs buffered for the publish thread before the oldest is dropped
  int max_step_count = 10000000;   // bound on the steps of one step / advance call
  bool sync_mode = RigSettings{}.sync_mode;  // running: one control period per command
  double sync_period = 0.0;                  // sync mode's control period [t0]; 0: 1/output.velocity_rate
  double sync_timeout = RigSettings{}.sync_timeout;  // wall s a period waits for its command
  std::string
      checkpoint_path;  // save_checkpoint's file when its request names none; empty: from the node's name
  bool publish_clock = true;         // publish /clock (with /use_sim_time); one rig per master
  std::string frame_prefix;          // tf frames <prefix>/bed, <prefix>/intruder; unset: from the namespace
  std::string resume_from;           // a checkpoint to start from; empty: a new packing
  std::string wait_for_subscribers;  // topics whose subscribers the rig waits for before it starts
};

// How long the start waits for ~wait_for_subscribers before it goes on
// with a WARN [wall s] (the table's help quotes it).
constexpr double kWaitForSubscribersS = 30.0;

struct NodeParam {
  enum class Type { Double, Int, Bool, String };
  std::string name;  // without the ~
  Type type = Type::Double;
  std::string units;
  std::string range;  // as the messages and the README show it; empty: any
  std::string help;
  // The check behind `range`: numbers lo..hi (open or closed ends; the
  // value 0 may be allowed on its own), strings one of `choices`.
  double lo = 0, hi = 0;
  bool lo_open = false, hi_open = false, zero_ok = false, bounded = false;
  std::vector<std::string> choices;
  bool per_call = false;      // read at each service call, not at start-up
  std::string shown_default;  // README's default column where the value alone says too little
  double NodeParams::*d = nullptr;
  int NodeParams::*i = nullptr;
  bool NodeParams::*b = nullptr;
  std::string NodeParams::*s = nullptr;
};

const std::vector<NodeParam>& nodeParams();
const NodeParam* findNodeParam(const std::string& name);
const char* typeName(NodeParam::Type t);  // double, int, bool, string

// The value as text, from p (the defaults: NodeParams{}).
std::string valueText(const NodeParam& k, const NodeParams& p);
// "" when p's value of k is in range, else "invalid parameter ~name = value: valid range".
std::string checkNodeParam(const NodeParam& k, const NodeParams& p);
// The first parameter out of range (start-up ones only), or "".
std::string validateNodeParams(const NodeParams& p);
// The README's rows of the node's parameter table, one per parameter.
std::string nodeParamMarkdown();

// Private parameters the node neither reads nor writes.  rel is a name
// below the node's namespace ("drag_force", "grains/n"); it is the node's
// when its first part is in the table or in `also_known` (what the shell
// owns besides: ~scene, the values it sets for clients, dynamic_reconfigure's).
bool isNodeParamName(const std::string& rel, const std::vector<std::string>& also_known);
// The WARN for one the node does not know: that it is ignored and, where one
// fits, what was meant: a scene key belongs under ~scene/ (~drag_force ->
// ~scene/drag_force), a near miss of a table name is named (~real_time_factr).
std::string ignoredParamWarning(const std::string& rel);

}  // namespace granular_drag
