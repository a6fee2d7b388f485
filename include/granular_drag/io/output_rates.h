// RunConfig's output.* rates as the core scheduler takes them (core cannot
// include io/scene_file.h, so the copy is made on this side of the line).
#pragma once

#include "granular_drag/core/scheduler.h"
#include "granular_drag/io/scene_file.h"

namespace granular_drag {

inline OutputRates outputRates(const RunConfig& rc) {
  OutputRates r;
  r.velocity_rate = rc.velocity_rate;
  r.stress_rate = rc.stress_rate;
  r.stress_sample_rate = rc.stress_sample_rate;
  r.stress_cell = rc.stress_cell;
  r.kernel_width = rc.kernel_width;
  r.surface_bins = rc.surface_bins;
  return r;
}

}  // namespace granular_drag
