// granular_drag_sim's command line: its options (kUsage, the text of
// --help) and their parse into Args.  What each option does is the run's
// business (granular_drag_sim.cpp); here only what was asked, checked for
// form: a bad option or value throws SceneError naming it.
#pragma once

#include <string>
#include <vector>

namespace granular_drag {

extern const char* const kUsage;

struct Args {
  std::string scene, bag, summary, packing, checkpoint, resume;
  double checkpoint_every = 0;
  std::vector<std::string> sets;  // every --set, --drag-force, --time, --seed as "key=value", in order
  bool quiet = false, print_scene = false, list_keys = false, compress = false, force = false;
  std::string drag_force;  // --drag-force's value, if given (warned of where the drive mode ignores it)
};

// -h / --help prints kUsage and exits 0.
Args parse(int argc, char** argv);

}  // namespace granular_drag
