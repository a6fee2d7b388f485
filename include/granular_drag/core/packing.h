// Packing preparation: an overlap-free bed at the target phi from a seed.
//
// Method: grains are placed uniformly at random with their radii scaled down
// (phi_eff ~ 0.2), then grown in stages to full size; after each stage the
// harmonic overlap energy U = sum 1/2 kn delta^2 is minimised with FIRE
// (Bitzek et al., PRL 97, 170201 (2006)) with the intruder and the walls held
// fixed.  Below jamming (phi_J ~ 0.84 for this mixture) the minimum is U = 0,
// so the last stage ends when the largest overlap is below
// scene.packing.max_overlap.  The box is sized from phi (scene.cpp), so the
// achieved phi equals the target by construction; the largest overlap is what
// relaxation must deliver, and is checked.
#pragma once

#include <cstdint>
#include <functional>
#include <stdexcept>
#include <string>

#include "granular_drag/core/scene.h"
#include "granular_drag/core/state.h"

namespace granular_drag {

// Raised when scene.packing.progress returns false.
struct PackingCancelled : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Fills `s` (particles, walls, radii, masses; velocities zero).  Throws
// SceneError if relaxation does not reach the overlap bound in the budget,
// PackingCancelled if scene.packing.progress asked to stop.
//
// Cancel latency: the progress hook is polled about every 2e5 particle
// visits of whatever loop runs (sizing the arrays, placement, renumbering,
// each relaxation iteration, and every NeighborList::kPollRows rows of a
// neighbour build), so a stop is seen within milliseconds at any N; the
// polls only read, so the packing is bitwise the same with or without them.
void preparePacking(const Scene& scene, uint64_t seed, State& s);

// What a progress line says: the phase ("placement", "setup"), or during
// relaxation "stage 3/7, iteration 446 of at most 200000, largest overlap
// 0.0015 d (target 0.0001)".  The tool and the node print it.
std::string packingProgressText(const PackingProgress& p);

// The same cancel point for Engine(Scene)'s first neighbour list of the
// packed bed (phase "setup"): a hook for NeighborList::setPoll, or empty
// when scene.packing.progress is.
std::function<void()> packingSetupPoll(const Scene& scene);

// Places the particles of the scene (radii, masses, species, walls, intruder
// at the origin) without positions for the grains; used by tests that build
// bespoke states.  `poll` (if any) is called between its chunks of work,
// with the particles visited since its last call.
void layoutParticles(const Scene& scene, State& s, const std::function<void(long)>& poll = {});

// splitmix64: a small, portable, seedable generator (Steele et al. 2014).
struct SplitMix64 {
  uint64_t z;
  explicit SplitMix64(uint64_t seed) : z(seed) {}
  uint64_t next() {
    uint64_t r = (z += 0x9E3779B97F4A7C15ull);
    r = (r ^ (r >> 30)) * 0xBF58476D1CE4E5B9ull;
    r = (r ^ (r >> 27)) * 0x94D049BB133111EBull;
    return r ^ (r >> 31);
  }
  double uniform() { return (next() >> 11) * (1.0 / 9007199254740992.0); }  // [0, 1)
};

}  // namespace granular_drag
