// granular_drag_sim's command line (see sim_options.h).
#include "sim_options.h"

#include <cmath>
#include <cstdlib>
#include <iostream>

#include "granular_drag/core/scene.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

const char* const kUsage =
    "usage: granular_drag_sim --scene FILE [options]\n"
    "  --scene FILE        scene YAML (config/paper_phi080.yaml, config/paper_phi075.yaml);\n"
    "                      without it the built-in scene (the keys' defaults, --list-keys)\n"
    "  --set KEY=VALUE     override a scene key (repeatable; a key set twice, also through\n"
    "                      the three options below, takes the later value), e.g. --set grains.n=500\n"
    "  --drag-force F      same as --set drag_force=F   [kn d]\n"
    "  --time T            same as --set run.time=T     [t0]\n"
    "  --seed S            same as --set seed=S\n"
    "  --bag PATH          record the rig's topics into a rosbag (written as PATH.active,\n"
    "                      renamed when closed; after a kill: rosbag reindex PATH.active)\n"
    "  --compress          LZ4-compress the bag\n"
    "  --summary PATH      write the JSON summary\n"
    "  --quiet             no progress output\n"
    "  --checkpoint PATH   save the full state at the end (also when interrupted)\n"
    "  --checkpoint-every T  and every T of sim time during the run [t0]\n"
    "  --resume PATH       continue from a checkpoint (its scene; --set may change\n"
    "                      run.*, output.* and compute.* keys only); run.time more\n"
    "                      is simulated\n"
    "  --print-scene       print the resolved scene YAML and exit\n"
    "  --write-packing P   write the prepared packing (before the run) as text: one line\n"
    "                      per particle: index species diameter mass x y (species 0 small,\n"
    "                      1 large, 2 intruder, 3 wall), with the box in a header\n"
    "  --list-keys         print every scene key with type, units and range, and exit\n"
    "  --force             run a scene above the work or memory limit (more than 1e12\n"
    "                      particle-steps, or more memory than /proc/meminfo has available)\n"
    "exit status: 0 done, 2 bad input, 3 cannot write output, 4 the engine's health\n"
    "guard stopped the run (NaN, overlap or energy bound), 130 interrupted\n";

Args parse(int argc, char** argv) {
  Args a;
  // an empty value (--bag "$UNSET") is refused like a missing one: it would
  // otherwise mean "no bag" and a run would record nothing without a word
  // and so is an option where a value belongs (--bag --quiet wrote a bag
  // named "--quiet"), and "-" for a file (it named a file "-", not stdout)
  auto need = [&](int& i) -> std::string {
    if (i + 1 >= argc) throw SceneError(std::string(argv[i]) + " needs a value\n" + kUsage);
    const std::string v = argv[i + 1];
    if (v.empty()) throw SceneError(std::string(argv[i]) + " needs a value, not an empty string");
    if (v.size() > 2 && v.compare(0, 2, "--") == 0 &&
        std::string(kUsage).find("  " + v + " ") != std::string::npos)
      throw SceneError(std::string(argv[i]) + " needs a value, not the option '" + v +
                       "' (a file of that name: ./" + v + ")");
    return argv[++i];
  };
  auto file = [&](int i) {
    const std::string opt = argv[i];
    if (i + 1 < argc && std::string(argv[i + 1]) == "-")
      throw SceneError(
          opt + " '-': standard input and output are not supported: name a file (./- for one named -)");
  };
  // no options at all: the usage, not a 2000 t0 run of the built-in scene
  if (argc <= 1) throw SceneError(std::string("no options given\n") + kUsage);
  // an output or input given twice: the first would be dropped without a word
  auto once = [&](int& i, std::string& field) {
    const std::string opt = argv[i];
    file(i);
    const std::string v = need(i);
    if (!field.empty())
      throw SceneError(opt + " is given twice ('" + field + "', '" + v + "'): give it once");
    field = v;
  };
  // a value option given twice: the first would be dropped without a word
  std::string seen_value_opts;
  auto one = [&](const std::string& opt) {
    if (seen_value_opts.find(" " + opt + " ") != std::string::npos)
      throw SceneError(opt + " is given twice: give it once (or --set its key, whose later value wins)");
    seen_value_opts += " " + opt + " ";
  };
  for (int i = 1; i < argc; ++i) {
    std::string s = argv[i];
    if (s == "--drag-force" || s == "--time" || s == "--seed" || s == "--checkpoint-every") one(s);
    if (s == "--scene")
      once(i, a.scene);
    else if (s == "--set")
      a.sets.push_back(need(i));
    else if (s == "--drag-force") {
      a.drag_force = need(i);
      a.sets.push_back("drag_force=" + a.drag_force);
    } else if (s == "--time")
      a.sets.push_back("run.time=" + need(i));
    else if (s == "--seed")
      a.sets.push_back("seed=" + need(i));
    else if (s == "--bag")
      once(i, a.bag);
    else if (s == "--summary")
      once(i, a.summary);
    else if (s == "--write-packing")
      once(i, a.packing);
    else if (s == "--checkpoint")
      once(i, a.checkpoint);
    else if (s == "--resume")
      once(i, a.resume);
    else if (s == "--checkpoint-every") {
      const std::string v = need(i);
      // decimal only, as the scene keys read numbers: no blank, no hex, no
      // inf or nan spelt out, and no denormal (1e-310: a checkpoint every step)
      const bool decimal = v.find_first_not_of("0123456789.eE+-") == std::string::npos;
      char* end = nullptr;
      const double t = decimal ? std::strtod(v.c_str(), &end) : NAN;
      if (!decimal || end != v.c_str() + v.size() || !(t > 0) || !std::isfinite(t) || !std::isnormal(t))
        throw SceneError("--checkpoint-every = '" + v + "' is not valid: a sim time > 0 [t0], in decimal");
      a.checkpoint_every = t;
    } else if (s == "--quiet")
      a.quiet = true;
    else if (s == "--force")
      a.force = true;
    else if (s == "--compress")
      a.compress = true;
    else if (s == "--print-scene")
      a.print_scene = true;
    else if (s == "--list-keys")
      a.list_keys = true;
    else if (s == "-h" || s == "--help") {
      std::cout << kUsage;
      std::exit(0);
    } else {
      throw SceneError("unknown option '" + shown(s) + "'\n" + kUsage);
    }
  }
  if (a.checkpoint_every > 0 && a.checkpoint.empty())  // it would save nothing, without a word
    throw SceneError("--checkpoint-every needs --checkpoint PATH (the file it rewrites)");
  if (a.compress && a.bag.empty())  // as above: it would compress nothing
    throw SceneError("--compress needs --bag PATH (the bag it compresses)");
  return a;
}

}  // namespace granular_drag
