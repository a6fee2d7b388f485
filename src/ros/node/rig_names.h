// Names that make one rig distinct from another on the same master (README,
// "Many rigs on one master"): its tf frames and its default checkpoint file.
// Topics and services are relative names already, so a namespace separates
// them; /clock, /tf and /diagnostics are global by design.
#pragma once

#include <ros/node_handle.h>

#include <string>

namespace granular_drag {

struct RigFrames {
  std::string bed = "bed", intruder = "intruder";
};

// "rig1" + "bed" -> "rig1/bed"; an empty prefix gives "bed".  Leading and
// trailing slashes of the prefix are dropped (tf2 frame ids have no leading /).
std::string prefixedFrame(const std::string& prefix, const std::string& frame);
RigFrames rigFrames(const std::string& prefix);

// ~frame_prefix when set (even empty); else tf_prefix found up the namespace
// (the tf convention); else the node's namespace without the leading slash.
std::string framePrefix(ros::NodeHandle& pnh);

// "/rig1/granular_drag" -> "rig1.granular_drag.ckpt"; "/granular_drag" ->
// "granular_drag.ckpt".  The node's name is unique on a master, so two rigs
// never share the default file.
std::string defaultCheckpointPath(const std::string& node_name);

}  // namespace granular_drag
