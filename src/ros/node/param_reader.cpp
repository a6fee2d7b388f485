// The node's parameters from the ROS parameter server: the node's own (the
// table of io/node_params.h, type-checked) and ~scene (flattened into the
// scene key table's keys).
#include "param_reader.h"

#include <xmlrpcpp/XmlRpcException.h>

#include <algorithm>
#include <cstdio>

#include "granular_drag/io/message_text.h"

namespace granular_drag {

namespace {

// What a parameter of the wrong type holds, for the error message.
std::string xmlValue(XmlRpc::XmlRpcValue& v) {
  char buf[64];
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return static_cast<bool>(v) ? "true (a bool)" : "false (a bool)";
    case XmlRpc::XmlRpcValue::TypeInt:
      return std::to_string(static_cast<int>(v)) + " (an int)";
    case XmlRpc::XmlRpcValue::TypeDouble:
      std::snprintf(buf, sizeof buf, "%g (a double)", static_cast<double>(v));
      return buf;
    case XmlRpc::XmlRpcValue::TypeString:
      return "'" + shown(static_cast<std::string>(v)) + "' (a string)";  // a 1 MB one was echoed whole
    default:
      return "a list or mapping";
  }
}

// XmlRpc scalar -> the text setKey() parses.
std::string scalarText(XmlRpc::XmlRpcValue& v, const std::string& key) {
  switch (v.getType()) {
    case XmlRpc::XmlRpcValue::TypeBoolean:
      return static_cast<bool>(v) ? "true" : "false";
    case XmlRpc::XmlRpcValue::TypeInt:
      return std::to_string(static_cast<int>(v));
    case XmlRpc::XmlRpcValue::TypeDouble: {
      char buf[64];
      std::snprintf(buf, sizeof buf, "%.17g", static_cast<double>(v));
      return buf;
    }
    case XmlRpc::XmlRpcValue::TypeString:
      return static_cast<std::string>(v);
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

// One parameter of the table from the server into p; "" or what is wrong.
std::string readParam(ros::NodeHandle& pnh, const NodeParam& k, NodeParams& p) {
  XmlRpc::XmlRpcValue v;
  if (!pnh.getParam(k.name, v)) return "";  // the default
  const auto t = v.getType();
  using X = XmlRpc::XmlRpcValue;
  switch (k.type) {
    case NodeParam::Type::Double:
      if (t == X::TypeDouble)
        p.*k.d = static_cast<double>(v);
      else if (t == X::TypeInt)
        p.*k.d = static_cast<int>(v);
      else
        break;
      return "";
    case NodeParam::Type::Int:
      if (t != X::TypeInt) break;
      p.*k.i = static_cast<int>(v);
      return "";
    case NodeParam::Type::Bool:
      if (t != X::TypeBoolean) break;
      p.*k.b = static_cast<bool>(v);
      return "";
    case NodeParam::Type::String:
      if (t != X::TypeString) break;
      p.*k.s = static_cast<std::string>(v);
      return "";
  }
  const std::string type = typeName(k.type);
  return "invalid parameter ~" + k.name + " = " + xmlValue(v) + ": expected " +
         (type == "int" ? "an " : "a ") + type + (k.range.empty() ? "" : ", valid " + k.range);
}

}  // namespace

std::string readNodeParams(ros::NodeHandle& pnh, NodeParams& p) {
  for (const NodeParam& k : nodeParams()) {
    if (k.per_call) continue;
    const std::string err = readParam(pnh, k, p);
    if (!err.empty()) return err;
  }
  return validateNodeParams(p);
}

std::vector<std::pair<std::string, std::string>> sceneParams(ros::NodeHandle& pnh, bool& present) {
  std::vector<std::pair<std::string, std::string>> kv;
  XmlRpc::XmlRpcValue v;
  present = pnh.getParam("scene", v);
  if (!present) return kv;
  if (v.getType() != XmlRpc::XmlRpcValue::TypeStruct)
    throw SceneError("~scene must be a mapping of keys (load a scene file with <rosparam ns=\"scene\">)");
  flatten(v, "", kv);
  return kv;
}

std::vector<std::string> ignoredParamWarnings(ros::NodeHandle& pnh,
                                              const std::vector<std::string>& also_known) {
  std::vector<std::string> names, out;
  if (!pnh.getParamNames(names)) return out;  // no master: nothing to read either
  const std::string prefix = pnh.getNamespace() + "/";
  std::sort(names.begin(), names.end());
  for (const std::string& n : names) {
    if (n.compare(0, prefix.size(), prefix) != 0) continue;
    const std::string rel = n.substr(prefix.size());
    if (!isNodeParamName(rel, also_known)) out.push_back(ignoredParamWarning(rel));
  }
  return out;
}

}  // namespace granular_drag
