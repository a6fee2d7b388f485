// cfg/Rig.cfg against the node's parameter table.  dynamic_reconfigure
// needs each live setting declared in its own .cfg (its generator writes
// RigConfig.h from it), with a default and a help text; the values are the
// node's (io/node_params.h, whose defaults are core's RigSettings), so this
// pins the .cfg's copy to them: every default, every "valid RANGE" in a
// help text and every choice of an enum, for every live setting.
#include <gtest/gtest.h>

#include <set>
#include <string>

#include "granular_drag/RigConfig.h"
#include "granular_drag/io/node_params.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {
namespace {

std::string descriptionOf(const std::string& name) {
  for (const auto& d : RigConfig::__getParamDescriptions__())
    if (d->name == name) return d->description;
  return "";
}

std::set<std::string> choicesOf(const std::string& name) {
  std::set<std::string> out;
  for (const auto& d : RigConfig::__getParamDescriptions__()) {
    if (d->name != name) continue;
    // edit_method: a Python dict literal whose enum entries carry 'value': '...'
    const std::string& e = d->edit_method;
    for (size_t at = e.find("'value': '"); at != std::string::npos; at = e.find("'value': '", at + 1)) {
      const size_t b = at + 10, end = e.find('\'', b);
      out.insert(e.substr(b, end - b));
    }
  }
  return out;
}

TEST(RigConfig, DefaultsAndRangesAreTheNodeTables) {
  const RigConfig& cfg = RigConfig::__getDefault__();
  const NodeParams node;
  // every live setting the .cfg declares, with the node's own default
  const struct {
    const char* name;
    double cfg, node;
  } numbers[] = {{"real_time_factor", cfg.real_time_factor, node.real_time_factor},
                 {"marker_rate", cfg.marker_rate, node.marker_rate},
                 {"marker_max_wall_rate", cfg.marker_max_wall_rate, node.marker_max_wall_rate},
                 {"max_drag_force", cfg.max_drag_force, node.max_drag_force},
                 {"max_drag_velocity", cfg.max_drag_velocity, node.max_drag_velocity}};
  for (const auto& n : numbers) {
    EXPECT_EQ(n.cfg, n.node) << "cfg/Rig.cfg's default of " << n.name;
    const NodeParam* p = findNodeParam(n.name);
    ASSERT_TRUE(p) << n.name;
    EXPECT_NE(descriptionOf(n.name).find("valid " + p->range), std::string::npos)
        << "cfg/Rig.cfg's help of " << n.name << " does not say 'valid " << p->range
        << "': " << descriptionOf(n.name);
  }
  EXPECT_EQ(cfg.marker_color, node.marker_color);
  EXPECT_EQ(cfg.stress_marker_component, node.stress_marker_component);
  for (const char* name : {"marker_color", "stress_marker_component"}) {
    const NodeParam* p = findNodeParam(name);
    ASSERT_TRUE(p) << name;
    EXPECT_EQ(choicesOf(name), std::set<std::string>(p->choices.begin(), p->choices.end())) << name;
  }
  // ~velocity_rate is the scene's output.velocity_rate, live
  EXPECT_EQ(cfg.velocity_rate, RunConfig{}.velocity_rate);
  std::string range;
  for (const auto& k : sceneKeys())
    if (k.key == "output.velocity_rate") range = k.range;
  ASSERT_FALSE(range.empty());
  EXPECT_NE(descriptionOf("velocity_rate").find("valid " + range), std::string::npos)
      << descriptionOf("velocity_rate");
  // nothing in the .cfg that the checks above do not cover
  EXPECT_EQ(RigConfig::__getParamDescriptions__().size(), 8u);
}

}  // namespace
}  // namespace granular_drag
