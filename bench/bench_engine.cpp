// Engine throughput on the phi = 0.80 paper scene: particle-steps per second
// on one core, for several N.  A plain timing harness (no assertions: speed
// is measured here, never asserted in a test).
//
//   granular_drag_bench [--n 2000,20000,200000] [--particle-steps 2e8] [--ledger]
// Each N: prepare the packing (timed apart), run 200 warm-up steps, then
// enough steps for ~particle-steps particle updates; print one line per N.
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <vector>

#include "granular_drag/engine.h"

using namespace granular_drag;

int main(int argc, char** argv) {
  std::vector<int> ns = {2000, 20000, 200000};
  double budget = 2e8;
  bool ledger = false;
  double F = 0.025;
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--n" && i + 1 < argc) {
      ns.clear();
      std::stringstream ss(argv[++i]);
      std::string tok;
      while (std::getline(ss, tok, ',')) ns.push_back(std::atoi(tok.c_str()));
    } else if (a == "--particle-steps" && i + 1 < argc) {
      budget = std::atof(argv[++i]);
    } else if (a == "--drag-force" && i + 1 < argc) {
      F = std::atof(argv[++i]);
    } else if (a == "--ledger") {
      ledger = true;
    } else {
      std::fprintf(stderr, "usage: %s [--n N1,N2,...] [--particle-steps X] [--drag-force F] [--ledger]\n", argv[0]);
      return 2;
    }
  }
  std::printf("# phi=0.80 paper scene, F_drag=%g, one core, ledger %s\n", F, ledger ? "on" : "off");
  std::printf("%10s %12s %10s %12s %14s %8s %8s %8s %8s\n", "N", "pack_s", "steps", "run_s", "pstep_per_s",
              "kick_%", "nbr_%", "force_%", "kick2_%");
  for (int n : ns) {
    Scene sc;
    sc.grains.n = n;
    sc.drag_force = F;
    auto t0 = std::chrono::steady_clock::now();
    Engine e(sc);
    double pack = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    e.enableLedger(ledger);
    e.step(200);
    const StepProfile p0 = e.profile();
    int steps = std::max(100, static_cast<int>(budget / (n + 1)));
    t0 = std::chrono::steady_clock::now();
    e.step(steps);
    double run = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const StepProfile& p = e.profile();
    double tot = p.total() - p0.total();
    std::printf("%10d %12.2f %10d %12.3f %14.4g %8.1f %8.1f %8.1f %8.1f\n", n, pack, steps, run,
                steps * double(n + 1) / run, 100 * (p.kick_drift - p0.kick_drift) / tot,
                100 * (p.neighbors - p0.neighbors) / tot, 100 * (p.forces - p0.forces) / tot,
                100 * (p.kick - p0.kick) / tot);
    std::fflush(stdout);
  }
  return 0;
}
