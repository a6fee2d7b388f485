// Reading the node's parameters from the parameter server (param_reader.cpp).
#pragma once

#include <ros/node_handle.h>

#include <string>
#include <utility>
#include <vector>

#include "granular_drag/io/node_params.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

// Every start-up parameter of the table into p (absent: the default); ""
// or the first problem: "invalid parameter ~name = value: ..." for a wrong
// type or a value out of range.
std::string readNodeParams(ros::NodeHandle& pnh, NodeParams& p);

// ~scene flattened to (key.sub, value text) pairs of the scene key table;
// present false when there is no ~scene.  Throws SceneError (not a
// mapping, a non-scalar leaf) or XmlRpc::XmlRpcException.
std::vector<std::pair<std::string, std::string>> sceneParams(ros::NodeHandle& pnh, bool& present);

// One WARN (io/node_params.h, ignoredParamWarning) per private parameter on
// the server that the node neither reads nor writes; also_known: the names
// the shell owns besides the table's.
std::vector<std::string> ignoredParamWarnings(ros::NodeHandle& pnh,
                                              const std::vector<std::string>& also_known);

}  // namespace granular_drag
