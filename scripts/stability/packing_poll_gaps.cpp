// Packing poll probe: the longest wall time between two calls of the
// packing's progress hook (Scene::packing.progress, the headless tool's
// SIGINT/SIGTERM check), per phase, over the first LIMIT seconds of packing
// a bed of N grains (paper defaults, phi 0.80).  The tool's interrupt
// latency is at most this gap plus its teardown (docs/STABILITY.md, attack 5).
//
// Not part of the package build; compile against a Release build's core:
//   g++ -std=c++17 -O3 -fopenmp -Iinclude scripts/stability/packing_poll_gaps.cpp \
//       build/devel/lib/libgranular_drag_core.a -o build/packing_poll_gaps
//   build/packing_poll_gaps 2000000 30     # N, LIMIT [wall s]; then cancels
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <map>
#include <string>

#include "granular_drag/core/engine.h"
#include "granular_drag/core/packing.h"

using namespace granular_drag;
using Clock = std::chrono::steady_clock;

int main(int argc, char** argv) {
  Scene sc;
  sc.grains.n = argc > 1 ? std::atoi(argv[1]) : 2000000;
  const double limit = argc > 2 ? std::atof(argv[2]) : 30;
  const Clock::time_point t0 = Clock::now();
  Clock::time_point last = t0;
  struct Phase {
    long calls = 0;
    double worst = 0;
    int stage = 0;
    long iteration = 0;
  };
  std::map<std::string, Phase> phases;
  sc.packing.progress = [&](const PackingProgress& p) {
    const Clock::time_point now = Clock::now();
    const double gap = std::chrono::duration<double>(now - last).count();
    Phase& ph = phases[p.phase];
    ++ph.calls;
    if (gap > ph.worst) ph = Phase{ph.calls, gap, p.stage, p.iteration};
    last = now;
    return std::chrono::duration<double>(now - t0).count() < limit;
  };
  bool cancelled = false;
  try {
    Engine e(sc);
  } catch (const PackingCancelled&) {
    cancelled = true;
  }
  const Clock::time_point t1 = Clock::now();
  for (const auto& [name, ph] : phases)
    std::printf("%-10s %6ld calls, longest gap before a call %.3f s (stage %d, iteration %ld)\n",
                name.c_str(), ph.calls, ph.worst, ph.stage, ph.iteration);
  std::printf("N = %d: %s after %.1f s; last call to return %.3f s\n", sc.grains.n,
              cancelled ? "cancelled" : "packed", std::chrono::duration<double>(t1 - t0).count(),
              std::chrono::duration<double>(t1 - last).count());
  return 0;
}
