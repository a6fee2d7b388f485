// The prepared packing as text (granular_drag_sim --write-packing): one line
// per particle, "index species diameter mass x y" (species 0 small, 1 large,
// 2 intruder, 3 wall), after a header with the box, the counts and dt.
// bench/compare feeds it to LAMMPS.  No ROS include.
#pragma once

#include <functional>
#include <stdexcept>
#include <string>

#include "granular_drag/core/state.h"

namespace granular_drag {

struct PackingFileCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Written to path.tmp and renamed over path: a failed or stopped write
// leaves no partial file under the name, and no path.tmp.  A line is ~0.5 us
// (2e7 grains: ~10 s), so `stop` is polled every kPackingPollLines lines;
// true throws PackingFileCancelled.  A failed write (a full disk) throws
// FileError naming the path and the reason.
constexpr int kPackingPollLines = 16384;
void writePackingFile(const State& s, double dt, const std::string& path, const std::function<bool()>& stop);

}  // namespace granular_drag
