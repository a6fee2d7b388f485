// granular_drag_sim's checks before any work (docs/STABILITY.md): the
// outputs (each a place for a file, none an input, another output or the
// file another output is written to first) and the run's size (absurd work
// or memory refused with the estimate unless --force).  Each returns 0, or
// the exit status after printing why.
#pragma once

#include "granular_drag/io/scene_file.h"
#include "sim_options.h"

namespace granular_drag {

// Resolves outputs named through a symbolic link to their target (in args).
int checkOutputs(Args& args);
// The scene's particle-steps and memory (particles, intruder samples and
// stress grid cells; refused above the limits unless args.force), and a
// --checkpoint-every shorter than one step.
int checkBudget(const SceneFile& sf, const Args& args);

}  // namespace granular_drag
