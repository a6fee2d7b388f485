// See rig_names.h.
#include "rig_names.h"

#include <ros/this_node.h>

#include <algorithm>

namespace granular_drag {

namespace {
std::string trimSlashes(std::string s) {
  while (!s.empty() && s.front() == '/') s.erase(s.begin());
  while (!s.empty() && s.back() == '/') s.pop_back();
  return s;
}
}  // namespace

std::string prefixedFrame(const std::string& prefix, const std::string& frame) {
  const std::string p = trimSlashes(prefix);
  return p.empty() ? frame : p + "/" + frame;
}

RigFrames rigFrames(const std::string& prefix) {
  RigFrames f;
  f.bed = prefixedFrame(prefix, "bed");
  f.intruder = prefixedFrame(prefix, "intruder");
  return f;
}

std::string framePrefix(ros::NodeHandle& pnh) {
  std::string p;
  if (pnh.getParam("frame_prefix", p)) return trimSlashes(p);
  std::string key;
  if (pnh.searchParam("tf_prefix", key) && pnh.getParam(key, p)) return trimSlashes(p);
  return trimSlashes(ros::this_node::getNamespace());
}

std::string defaultCheckpointPath(const std::string& node_name) {
  std::string n = trimSlashes(node_name);
  std::replace(n.begin(), n.end(), '/', '.');
  return (n.empty() ? std::string("granular_drag") : n) + ".ckpt";
}

}  // namespace granular_drag
