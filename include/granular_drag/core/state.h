// State: the hot per-particle arrays (structure of arrays) and the cold data.
//
// Layout of the particle index space, fixed for a run:
//   0                 the intruder
//   1 .. N            mobile grains
//   N+1 .. N+Nw       wall particles (fixed: inv_mass = 0, never integrated)
// Walls live in the same arrays so that the neighbour search and the contact
// loop treat every pair alike; integration loops stop at N.
//
// Positions are kept wrapped to x in [-Lx/2, Lx/2); the intruder's unwrapped
// x is x[0] + Lx * intruder_image.
#pragma once

#include <cstdint>
#include <functional>
#include <vector>

namespace granular_drag {

struct State {
  // hot: read and written every step
  std::vector<double> x, y;          // position [d]
  std::vector<double> vx, vy;        // velocity [d/t0] at the full step
  std::vector<double> w;             // angular velocity [1/t0]
  std::vector<double> fx, fy;        // force [kn d] (contact + drag, without bottom friction)
  std::vector<double> tq;            // torque [kn d^2]
  std::vector<double> vpx, vpy, wp;  // predicted full-step velocities used by the dashpots
  // warm: read every step, written once
  std::vector<double> radius;       // [d]
  std::vector<double> inv_mass;     // 1/m, 0 for walls
  std::vector<double> inv_inertia;  // 1/I, I = m a^2 / 2 (disk), 0 for walls
  // cold
  std::vector<double> mass;
  std::vector<uint8_t> species;  // 0 small, 1 large, 2 intruder, 3 wall

  int n_grains = 0;  // N
  int n_walls = 0;
  double Lx = 0, Ly = 0;
  double time = 0;
  uint64_t step = 0;
  int64_t intruder_image = 0;
  double intruder_angle = 0;  // the intruder's rotation angle [rad], the spin w[0] summed over steps (display
                              // only: not in the state hash; kept by checkpoints from version 02 on)

  int size() const { return static_cast<int>(x.size()); }
  int mobileEnd() const { return n_grains + 1; }  // one past the last integrated particle
  // Every array to n zeros; `between` (if any) is called after each array
  // (the packing's cancel point: 16 arrays of a 2e6-grain bed take ~0.8 s).
  void resize(int n, const std::function<void()>& between = {});
  double intruderXUnwrapped() const { return x[0] + Lx * static_cast<double>(intruder_image); }
};

enum Species : uint8_t { kSmall = 0, kLarge = 1, kIntruder = 2, kWall = 3 };

}  // namespace granular_drag
