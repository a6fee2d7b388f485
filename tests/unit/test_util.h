// Small scenes for unit tests.
#pragma once

#include <algorithm>
#include <memory>

#include "granular_drag/core/engine.h"

namespace granular_drag {
namespace test {

// A tiny bed: n grains of one size, a unit intruder held at the origin, no
// gravity unless asked.  Tests move the grains by hand via mutableState().
inline Scene tinyScene(int n = 2, double g = 0.0) {
  Scene sc;
  sc.grains.n = std::max(n, 30);  // room: the box scales with N; extra grains are parked
  sc.grains.small_fraction = 1.0;
  sc.intruder.diameter = 1.0;
  sc.phi = 0.06;
  sc.bottom.g = g;
  sc.drag_force = 0.0;
  sc.drive.mode = DriveMode::Held;
  sc.dt_fraction = 0.02;  // the hand-built contacts below are sized for t_c/50, not the default
  return sc;
}

// Park every grain except those in `keep` far apart on a line near y = y0
// so they never touch (bespoke tests use grains 1..).
inline void parkGrains(State& s, int first_free, double y0) {
  const int per_row = static_cast<int>(s.Lx / 1.5);
  for (int i = first_free; i < s.mobileEnd(); ++i) {
    const int k = i - first_free;
    s.x[i] = -0.5 * s.Lx + 1.5 * (k % per_row) + 0.75;
    s.y[i] = y0 - 1.5 * (k / per_row);
    s.vx[i] = s.vy[i] = s.w[i] = 0;
  }
}

// A 200-grain bed whose packing hook cancels once *stop is true: what a
// node shutting down does to a reset's packing.
inline Scene cancellableBed(const std::shared_ptr<bool>& stop, double drag_force) {
  Scene sc;
  sc.grains.n = 200;
  sc.drag_force = drag_force;
  sc.packing.progress = [stop](const PackingProgress&) { return !*stop; };
  return sc;
}

}  // namespace test
}  // namespace granular_drag
