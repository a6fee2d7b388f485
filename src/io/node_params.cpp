// The node's parameter table (see node_params.h).
#include "granular_drag/io/node_params.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>

#include "granular_drag/io/message_text.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

namespace {

using T = NodeParam::Type;
constexpr double kInf = std::numeric_limits<double>::infinity();

NodeParam base(std::string name, T type, std::string units, std::string range, std::string help) {
  NodeParam k;
  k.name = std::move(name);
  k.type = type;
  k.units = std::move(units);
  k.range = std::move(range);
  k.help = std::move(help);
  return k;
}

NodeParam num(std::string name, double NodeParams::*d, std::string units, std::string range, double lo,
              bool lo_open, double hi, bool hi_open, bool zero_ok, std::string help) {
  NodeParam k = base(std::move(name), T::Double, std::move(units), std::move(range), std::move(help));
  k.d = d;
  k.lo = lo;
  k.lo_open = lo_open;
  k.hi = hi;
  k.hi_open = hi_open;
  k.zero_ok = zero_ok;
  k.bounded = true;
  return k;
}

NodeParam integer(std::string name, int NodeParams::*i, std::string units, std::string range, double lo,
                  std::string help, bool per_call = false) {
  NodeParam k = base(std::move(name), T::Int, std::move(units), std::move(range), std::move(help));
  k.i = i;
  k.lo = lo;
  k.hi = kInf;
  k.hi_open = true;
  k.bounded = true;
  k.per_call = per_call;
  return k;
}

NodeParam text(std::string name, std::string NodeParams::*s, std::string range,
               std::vector<std::string> choices, std::string help, std::string shown_default = "",
               bool per_call = false) {
  NodeParam k = base(std::move(name), T::String, "-", std::move(range), std::move(help));
  k.s = s;
  k.choices = std::move(choices);
  k.shown_default = std::move(shown_default);
  k.per_call = per_call;
  return k;
}

std::string number(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%g", v);
  return buf;
}

std::vector<NodeParam> makeTable() {
  std::vector<NodeParam> t;
  t.push_back(num(
      "real_time_factor", &NodeParams::real_time_factor, "t0 per wall s", "0 or (0, 1e6]", 0, false, 1e6,
      false, true,
      "1: tracks the wall clock; 0: as fast as possible. If the node cannot keep up, it does not burst to "
      "catch up"));
  t.push_back(num("clock_rate", &NodeParams::clock_rate, "1/t0", "(0, 1e6]", 0, true, 1e6, false, false,
                  "`/clock` rate in sim time"));
  t.push_back(num(
      "clock_max_wall_rate", &NodeParams::clock_max_wall_rate, "Hz (wall)", "(0, 1e6]", 0, true, 1e6, false,
      false,
      "cap on the timed `/clock` messages per wall second (as Gazebo's `pub_clock_frequency`): as fast as "
      "possible, ticks closer than its inverse are left out"));
  t.push_back(
      num("marker_rate", &NodeParams::marker_rate, "1/t0", "(0, 1e3]", 0, true, 1e3, false, false,
          "`particles` rate, as the nearest whole number of steps (5 at dt = 0.0891 t0: every 2 steps, "
          "5.6 /t0), thinned further by `~marker_max_wall_rate`"));
  t.push_back(
      num("marker_max_wall_rate", &NodeParams::marker_max_wall_rate, "Hz (wall)", "(0, 1e3]", 0, true, 1e3,
          false, false,
          "cap on `particles` snapshots per wall second (what a display draws); matters when the sim runs "
          "faster than real time"));
  t.push_back(
      text("marker_color", &NodeParams::marker_color, "`speed`, `pressure`", {"speed", "pressure"},
           "grain colour: speed \\|v\\|, or contact pressure (sum of \\|F\\| of a grain's contacts / its "
           "perimeter, kn). Both are normalised to the largest value in the snapshot"));
  t.push_back(text("stress_marker_component", &NodeParams::stress_marker_component,
                   "`contact_xx` ... `contact_yy`, `kinetic_xx` ... `kinetic_yy`, `pressure`",
                   {"contact_xx", "contact_xy", "contact_yx", "contact_yy", "kinetic_xx", "kinetic_xy",
                    "kinetic_yx", "kinetic_yy", "pressure"},
                   "heat-map component; pressure = (sigma_xx + sigma_yy)/2 of contact + kinetic"));
  t.push_back(num(
      "command_timeout", &NodeParams::command_timeout, "t0 (sim time)", "0 or > 0", 0, false, kInf, true,
      true,
      "watchdog: with no valid command for this long, the force drops to 0 (force mode, F = 0), a WARN is "
      "logged and the diagnostics show it. The next valid command re-arms it"));
  t.back().shown_default = "0 (off)";
  // The command bounds are the scene's own ranges (drag_force [-0.1, 0.1], the
  // health guard's bound, docs/STABILITY.md; drive.velocity [-10, 10]): a
  // command accepted here is one a scene file could hold; lower them to
  // protect a run further (a unit test keeps them equal to the key table)
  t.push_back(num("max_drag_force", &NodeParams::max_drag_force, "kn d", "(0, 0.1]", 0, true, 0.1, false,
                  false,
                  "accepted \\|drag_force\\|; at most the scene's `drag_force` range (the health guard's "
                  "bound, docs/STABILITY.md)"));
  t.push_back(
      num("max_drag_velocity", &NodeParams::max_drag_velocity, "d/t0", "(0, 10]", 0, true, 10, false, false,
          "accepted \\|drag_velocity\\|; at most the scene's `drive.velocity` range (at 0.3 d/t0 and "
          "above the intruder runs into grains faster than they give way and the health guard stops the "
          "rig: docs/STABILITY.md)"));
  {
    NodeParam k = base("start_paused", T::Bool, "-", "", "start paused (use `step` / `resume`)");
    k.b = &NodeParams::start_paused;
    t.push_back(k);
  }
  // a floor: at 1e-6 s the diagnostics timer alone took a whole core and a
  // pause call 2 s to be answered; a ceiling: ROS durations hold 2^31 s,
  // and 3e9 aborted the node ("Duration is out of dual 32-bit range")
  t.push_back(num("diagnostic_period", &NodeParams::diagnostic_period, "wall s", "[0.01, 1e6]", 0.01, false,
                  1e6, false, false, "`/diagnostics` period"));
  t.push_back(integer("publish_queue", &NodeParams::publish_queue, "messages", ">= 10", 10,
                      "publish jobs buffered before the oldest is dropped (counted)"));
  t.push_back(
      integer("max_step_count", &NodeParams::max_step_count, "steps", ">= 1", 1,
              "bound on K of one `step` call or `advance` goal; a larger one is refused naming the bound. An "
              "XML-RPC int: at most 2147483647 (2^31 - 1), above which roslaunch itself fails"));
  {
    NodeParam k =
        base("sync_mode", T::Bool, "-", "",
             "synchronous mode for topic controllers: while running, the rig advances one control period "
             "(up to its next intruder sample) only after a command arrived since the last period ended, "
             "or after `~sync_timeout` (logged, counted)");
    k.b = &NodeParams::sync_mode;
    t.push_back(k);
  }
  t.push_back(num(
      "sync_period", &NodeParams::sync_period, "t0", "0 or (0, 1e6]", 0, false, 1e6, false, true,
      "sync mode's control period: the intruder topics go out once per period; 0: 1/`output.velocity_rate`; "
      "in sync mode a period below one step (dt, `~dt`) is refused at start-up"));
  t.back().shown_default = "0 (1/`output.velocity_rate`)";
  t.push_back(num(
      "sync_timeout", &NodeParams::sync_timeout, "wall s", "(0, 1e6]", 0, true, 1e6, false, false,
      "sync mode: a period starts without a command after this long, once a first command came (a WARN at "
      "most every 5 s)"));
  t.push_back(
      text("checkpoint_path", &NodeParams::checkpoint_path, "", {},
           "file `save_checkpoint` writes when its request's `path` is empty; the default is one file per "
           "node, so rigs in other "
           "namespaces never overwrite each other's. One that is set is checked at start-up (a folder, "
           "device or FIFO, a missing or read-only folder: a FATAL naming it). A relative path, here or in "
           "a request, is taken from the node's cwd and named absolutely in the reply",
           "the node's name without the leading `/`, `/` as `.`, plus `.ckpt`: `granular_drag.ckpt`, "
           "`rig1.granular_drag.ckpt` in namespace `rig1` (relative to the node's cwd, `$ROS_HOME` under "
           "roslaunch)"));
  {
    NodeParam k =
        base("publish_clock", T::Bool, "-", "",
             "publish `/clock` (only when `/use_sim_time` is true). Exactly one rig on a master should: a "
             "rig with `true` that finds another `/clock` publisher logs a WARN naming it (checked every 2 "
             "wall s); a rig with `false` runs on its own sim time and stamps its messages with it");
    k.b = &NodeParams::publish_clock;
    t.push_back(k);
  }
  t.push_back(
      text("frame_prefix", &NodeParams::frame_prefix, "", {},
           "tf frames and `frame_id`s are `<prefix>/bed` and `<prefix>/intruder` (plain `bed`, `intruder` "
           "when empty). Unset: the `tf_prefix` parameter if one is found up the namespace, else the node's "
           "namespace without the leading `/`. It must be a valid ROS name of at most 256 characters (a "
           "FATAL otherwise)",
           "unset (`rig1` in namespace `/rig1`, empty in `/`)"));
  t.push_back(text(
      "resume_from", &NodeParams::resume_from, "a checkpoint file", {},
      "start from this checkpoint: its physics, state and drive; `~scene` keys may change `run.*`, "
      "`output.*` and `compute.*` (other keys only to the checkpoint's values); a bad file is a FATAL "
      "naming it; a large one logs `loading checkpoint: ...` every 3 wall s and a shutdown stops the load",
      "unset"));
  t.push_back(
      text("wait_for_subscribers", &NodeParams::wait_for_subscribers, "topic names, space-separated", {},
           "the rig starts stepping (free or in lockstep) only once each of these topics (relative names "
           "resolve in the node's namespace) has a subscriber and every subscriber the master lists for it "
           "is connected to this node, so that a recorder started beside it misses nothing; after " +
               number(kWaitForSubscribersS) +
               " wall s it starts anyway with a WARN naming the topics still waiting. drag.launch sets it to "
               "the recorded topics with `record:=true`",
           "empty (start at once)"));
  return t;
}

}  // namespace

const std::vector<NodeParam>& nodeParams() {
  static const std::vector<NodeParam> t = makeTable();
  return t;
}

const NodeParam* findNodeParam(const std::string& name) {
  for (const auto& k : nodeParams())
    if (k.name == name) return &k;
  return nullptr;
}

const char* typeName(NodeParam::Type t) {
  switch (t) {
    case T::Double:
      return "double";
    case T::Int:
      return "int";
    case T::Bool:
      return "bool";
    case T::String:
      return "string";
  }
  return "?";
}

std::string valueText(const NodeParam& k, const NodeParams& p) {
  switch (k.type) {
    case T::Double:
      return number(p.*k.d);
    case T::Int:
      return std::to_string(p.*k.i);
    case T::Bool:
      return p.*k.b ? "true" : "false";
    case T::String:
      return p.*k.s;
  }
  return "";
}

std::string checkNodeParam(const NodeParam& k, const NodeParams& p) {
  if (k.type == T::String) {
    if (k.choices.empty()) return "";
    for (const auto& c : k.choices)
      if (p.*k.s == c) return "";
    std::string valid;
    for (const auto& c : k.choices) valid += (valid.empty() ? "" : ", ") + c;
    return "invalid parameter ~" + k.name + " = '" + shown(p.*k.s) + "': valid " + valid;
  }
  if (!k.bounded) return "";
  const double v = k.type == T::Double ? p.*k.d : static_cast<double>(p.*k.i);
  bool ok = std::isfinite(v) && (k.lo_open ? v > k.lo : v >= k.lo) && (k.hi_open ? v < k.hi : v <= k.hi);
  if (k.zero_ok && v == 0) ok = true;
  if (ok) return "";
  return "invalid parameter ~" + k.name + " = " + valueText(k, p) + ": valid " + k.range;
}

std::string validateNodeParams(const NodeParams& p) {
  for (const auto& k : nodeParams()) {
    if (k.per_call) continue;
    const std::string err = checkNodeParam(k, p);
    if (!err.empty()) return err;
  }
  return "";
}

std::string nodeParamMarkdown() {
  const NodeParams defaults;
  std::string out;
  for (const auto& k : nodeParams()) {
    std::string def = k.shown_default;
    if (def.empty()) def = k.type == T::String ? "`" + valueText(k, defaults) + "`" : valueText(k, defaults);
    std::string row = "|";
    for (const std::string& cell :
         {"`~" + k.name + "`", std::string(typeName(k.type)), k.units, def, k.range, k.help})
      row += cell.empty() ? " |" : " " + cell + " |";
    out += row + "\n";
  }
  return out;
}

bool isNodeParamName(const std::string& rel, const std::vector<std::string>& also_known) {
  const std::string top = rel.substr(0, rel.find('/'));
  return findNodeParam(top) != nullptr ||
         std::find(also_known.begin(), also_known.end(), top) != also_known.end();
}

std::string ignoredParamWarning(const std::string& rel) {
  std::string msg = "unknown parameter ~" + rel + " ignored";
  std::string key = rel;
  std::replace(key.begin(), key.end(), '/', '.');
  for (const KeyInfo& k : sceneKeys())
    if (k.key == key)
      return msg + ": scene keys go under ~scene/, as ~scene/" + rel + " (README, \"The ROS rig\")";
  // a near miss of one of the node's own names: at most 2 edits, and fewer
  // than half the name's letters
  const NodeParam* best = nullptr;
  size_t best_d = 3;
  for (const NodeParam& k : nodeParams()) {
    const size_t d = editDistance(rel, k.name);
    if (d < best_d && 2 * d < k.name.size()) best = &k, best_d = d;
  }
  if (best) return msg + ": did you mean ~" + best->name + "?";
  return msg + ": the node's parameters are README's table (\"The ROS rig\"), scene keys go under ~scene/";
}

}  // namespace granular_drag
