// Scene files: YAML (yaml-cpp) <-> Scene + RunConfig, with command-line
// overrides (--set key=value).  One key table drives parsing, overrides,
// dumping (the resolved scene written into every bag), validation,
// --list-keys and README's parameter table (checked by a test), so a key
// cannot exist in one place and not another.  The declarations themselves
// (type, units, range, help) are data: core/scene.h (sceneParams) and
// runParams() below.
// No ROS include.
#pragma once

#include <string>
#include <vector>

#include "granular_drag/core/scene.h"
#include "granular_drag/core/scheduler.h"
#include "granular_drag/io/message_text.h"

namespace granular_drag {

// What a run does with the scene, beyond the physics: duration, output rates
// (all in sim time).
// The output rates' defaults are core's OutputRates' (written there once).
struct RunConfig {
  double time = 2000.0;     // run.time: simulated time [t0]
  double transient = -1.0;  // run.transient: start of steady state [t0]; < 0: detect
  double velocity_rate = OutputRates{}.velocity_rate;  // output.velocity_rate: intruder topics [1/t0]
  double stress_rate = OutputRates{}.stress_rate;  // output.stress_rate: stress grid messages [1/t0]; 0 off
  double stress_sample_rate =
      OutputRates{}.stress_sample_rate;              // output.stress_sample_rate: per window [1/t0]
  double stress_cell = OutputRates{}.stress_cell;    // output.stress_cell: grid cell [d]
  double kernel_width = OutputRates{}.kernel_width;  // output.kernel_width: coarse-graining width w [d]
  int surface_bins = OutputRates{}.surface_bins;     // output.surface_bins: sigma_rr(theta) bins
  bool ledger = true;                                // output.ledger: energy ledger on
};

struct SceneFile {
  Scene scene;
  RunConfig run;
  // Keys the parsed YAML set (parseSceneYaml); -1: not parsed from text.  A
  // scene file that sets none (empty, only comments, `{}`) runs every
  // default: the tool warns, since a truncated file looks the same.
  int keys_in_file = -1;
};

// The run's keys (run.*, output.*), declared once like the scene's
// (core/scene.h, sceneParams()); validateSceneFile checks them.
struct RunParam {
  ParamSpec spec;
  void* (*field)(RunConfig&);
};
const std::vector<RunParam>& runParams();

// Every key of a scene file, in file order, generated from sceneParams() and
// runParams(): type, units, range as text, help with the default appended
// (what --list-keys prints), the default and the bare help (README).
struct KeyInfo {
  std::string key, type, units, range, help;
  std::string default_value, meaning;
};
const std::vector<KeyInfo>& sceneKeys();
// README.md's "Scene parameters" table (markdown), generated from sceneKeys();
// tests/unit/test_scene_keys.cpp fails when README.md differs from it.
std::string sceneKeysMarkdown();

// Load a YAML file (throws SceneError with the file and key named).
SceneFile loadSceneFile(const std::string& path);
// Parse YAML text.
SceneFile parseSceneYaml(const std::string& text, const std::string& origin = "<string>");
// Apply "key=value" (value parsed as YAML scalar); throws SceneError.
void applyOverride(SceneFile& sf, const std::string& assignment);
void setKey(SceneFile& sf, const std::string& key, const std::string& value);
// Resolved scene as YAML text (every key, nested).
std::string dumpSceneYaml(const SceneFile& sf);
// Validate scene and run config (throws SceneError).
void validateSceneFile(const SceneFile& sf);
// What a valid scene will still do badly or not as meant, as a line for a
// warning ("; " between its parts), or "": a drive.velocity other than 0
// outside velocity mode (never read); compute.threads above the cores this
// process may run on (sched_getaffinity: taskset and cpusets count), where
// the extra threads only wait on each other (measured at N = 2e4 on 2
// cores: 64 threads 3x, 1024 threads 40x the run time of one; the same bits).
std::string sceneWarnings(const SceneFile& sf);

}  // namespace granular_drag
