// A restored state's values against its scene (see checkpoint_check.h).
#include "checkpoint_check.h"

#include <algorithm>

#include "granular_drag/core/packing.h"

namespace granular_drag {

namespace {
bool near(double a, double b) { return std::fabs(a - b) <= 1e-9 * std::max(1.0, std::fabs(b)); }

}  // namespace

void validateState(const Scene& sc, const State& s, const Check& c) {
  c.finite(s.time, "time");
  c.range(s.time, 0, 1e15, "time");
  // the step count: below 2^53 (the scheduler's stops are computed in
  // double; a crafted 2^64 - 1 spun there forever) and one with the time,
  // which is the steps' dt summed
  if (s.step > (uint64_t{1} << 53)) c.fail("step = " + std::to_string(s.step) + " is above 2^53");
  const double dt = sc.derived.dt, t_steps = static_cast<double>(s.step) * dt;
  if (!(std::fabs(s.time - t_steps) <= 1e-6 * t_steps + 2 * dt))
    c.fail("time " + Check::num(s.time) + " is not its " + std::to_string(s.step) +
           " steps of dt = " + Check::num(dt) + " (" + Check::num(t_steps) + ")");
  c.finite(s.Lx, "Lx");
  c.finite(s.Ly, "Ly");
  if (!near(s.Lx, sc.derived.Lx) || !near(s.Ly, sc.derived.Ly))
    c.fail("box " + Check::num(s.Lx) + " x " + Check::num(s.Ly) + " is not its scene's " +
           Check::num(sc.derived.Lx) + " x " + Check::num(sc.derived.Ly) +
           " (was the embedded scene edited?)");
  if (s.n_walls != 2 * sc.derived.n_wall_per_side)
    c.fail("n_walls = " + std::to_string(s.n_walls) + ", its scene has " +
           std::to_string(2 * sc.derived.n_wall_per_side));
  State ref;
  layoutParticles(sc, ref);  // radii, masses, walls as the scene makes them
  const int n = s.size(), n1 = s.mobileEnd();
  c.finite(s.x, "x");
  c.finite(s.y, "y");
  c.finite(s.vx, "vx");
  c.finite(s.vy, "vy");
  c.finite(s.w, "w");
  c.finite(s.fx, "fx");
  c.finite(s.fy, "fy");
  c.finite(s.tq, "tq");
  c.finite(s.vpx, "vpx");
  c.finite(s.vpy, "vpy");
  c.finite(s.wp, "wp");
  const double hx = 0.5 * s.Lx, hy = 0.5 * s.Ly;
  for (int i = 0; i < n; ++i) {
    const std::string at = "particle " + std::to_string(i);
    const int want = i == 0 ? kIntruder : i < n1 ? -1 : kWall;
    const int sp = s.species[i];
    if (want >= 0 ? sp != want : (sp != kSmall && sp != kLarge))
      c.fail(at + " has species " + std::to_string(sp) + ", its place needs " +
             (want == kIntruder ? "2 (intruder)"
              : want == kWall   ? "3 (wall)"
                                : "0 or 1 (a grain)"));
    // grains are renumbered by the packing: compare with a reference particle of the same species
    const int r = i == 0 || i >= n1 ? i : (sp == kSmall ? 1 : 1 + sc.derived.n_small);
    if (r < ref.size() &&
        (!near(s.radius[i], ref.radius[r]) || !near(s.mass[i], ref.mass[r]) ||
         !near(s.inv_mass[i], ref.inv_mass[r]) || !near(s.inv_inertia[i], ref.inv_inertia[r])))
      c.fail(at + ": radius " + Check::num(s.radius[i]) + ", mass " + Check::num(s.mass[i]) +
             " are not its species' in the scene (radius " + Check::num(ref.radius[r]) + ", mass " +
             Check::num(ref.mass[r]) + ")");
    if (i >= n1) {
      if (s.x[i] != ref.x[i] || s.y[i] != ref.y[i]) c.fail(at + " (a wall) is not where its scene puts it");
      continue;
    }
    if (!(s.x[i] >= -hx && s.x[i] <= hx) || !(s.y[i] >= -hy && s.y[i] <= hy))
      c.fail(at + " at (" + Check::num(s.x[i]) + ", " + Check::num(s.y[i]) + ") is outside the box " +
             Check::num(s.Lx) + " x " + Check::num(s.Ly));
  }
}

}  // namespace granular_drag
