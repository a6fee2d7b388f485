// Engine throughput on the built-in phi = 0.80 scene (the keys' defaults:
// the reference reading): particle-steps per second for
// several N.  A plain timing harness (no assertions: speed is measured here,
// never asserted in a test).
//
//   granular_drag_bench [--n 2000,20000,200000] [--particle-steps 2e8] [--ledger]
//                       [--threads T] [--sleep] [--kernel auto|vector|scalar] [--sleep-velocity v]
//                       [--sleep-time t] [--sleep-awake-start]
//                       [--phi p] [--drag-force F] [--dt-fraction f] [--skin s] [--seed k]
//                       [--time T0 [--transient T1]] [--record-every K [--stress] [--surface]]
//                       [--restitution]
// Each N: prepare the packing (timed apart), run 200 warm-up steps, then
// enough steps for ~particle-steps particle updates (or --time t0 of
// simulated time); print one line per N.  With --time the line also has the
// mean intruder speed after --transient (default: half the run), the energy
// residual per unit work (ledger on) and the mean fraction asleep.
// --record-every K records the contacts every K steps (the stress
// observables' input) to measure that cost; --stress and --surface
// accumulate those contacts and so need --record-every (refused without it).
// --restitution (one head-on collision's e_n error at this dt_fraction, no
// run) acts after every option is read, whatever their order.  A run's step
// count (--time / dt, or the collision's bound) must lie in [1, 1e9]:
// --dt-fraction 1e-300 or --time 1e-9 are refused by name, not run as
// -2^63 or 0 steps.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <sstream>
#include <string>
#include <vector>

#include "granular_drag/core/collision.h"
#include "granular_drag/core/engine.h"
#include "granular_drag/core/observables.h"

using namespace granular_drag;

namespace {
// The most steps one run (or the --restitution collision) may take: about a
// day of N = 2000 on one core; more is a typo (--dt-fraction 1e-300), and
// the count must fit a long and an int chunk.
constexpr double kMaxSteps = 1e9;

// An option's value: the whole text a finite number in [lo, hi] (an integer
// where `integer`), else the bench stops with exit 2 naming the option, the
// text and the range.  The scene's own keys are then checked by the engine.
double number(const std::string& opt, const char* text, double lo, double hi, bool integer = false) {
  char* end = nullptr;
  const double v = std::strtod(text, &end);
  if (end == text || *end != '\0' || !std::isfinite(v) || v < lo || v > hi ||
      (integer && v != std::floor(v))) {
    std::fprintf(stderr, "granular_drag_bench: %s = '%s' is not valid: %s in [%.16g, %.16g]\n", opt.c_str(),
                 text, integer ? "an integer" : "a finite number", lo, hi);
    std::exit(2);
  }
  return v;
}

int benchMain(int argc, char** argv) {
  std::vector<int> ns = {2000, 20000, 200000};
  double budget = 2e8, sim_time = 0, transient = -1;
  bool ledger = false;
  // --kernel auto|vector|scalar: the serial force phase's form (forces_vector.cpp)
  Engine::Kernel kernel = Engine::Kernel::Auto;
  Scene base;
  int record_every = 0;
  bool stress = false, surface = false, restitution_only = false;
  auto usage = [&](std::FILE* to) {
    std::fprintf(
        to,
        "usage: %s [--n N1,N2,...] [--particle-steps X] [--drag-force F] [--ledger] [--threads T] "
        "[--kernel auto|vector|scalar] [--sleep] [--sleep-velocity v] [--sleep-time t] "
        "[--sleep-awake-start] [--phi p] [--dt-fraction f] [--skin s] [--seed k] "
        "[--time T0] [--transient T1] [--record-every K [--stress] [--surface]] [--restitution]\n"
        "  --transient must be below --time (default: half of it); --stress and --surface need\n"
        "  --record-every (refused without it); --restitution acts after all options are read;\n"
        "  a run (--time / dt steps, or the --restitution collision's bound) takes 1 to %.0g steps\n",
        argv[0], kMaxSteps);
  };
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "--help" || a == "-h") {
      usage(stdout);
      return 0;
    }
    auto next = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "%s needs a value\n", a.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (a == "--n") {
      ns.clear();
      const std::string list = next();
      std::stringstream ss(list);
      std::string tok;
      while (std::getline(ss, tok, ',')) ns.push_back(static_cast<int>(number(a, tok.c_str(), 1, 2e7, true)));
      if (ns.empty() || list.back() == ',') {
        std::fprintf(stderr,
                     "granular_drag_bench: --n = '%s' is not valid: a comma list of integers in [1, 2e7]\n",
                     list.c_str());
        return 2;
      }
    } else if (a == "--particle-steps")
      budget = number(a, next(), 1, 1e15);
    else if (a == "--drag-force")
      base.drag_force = number(a, next(), -1e300, 1e300);
    else if (a == "--ledger")
      ledger = true;
    else if (a == "--threads")
      base.compute.threads = static_cast<int>(number(a, next(), 1, 1024, true));
    else if (a == "--kernel") {
      const std::string k = next();
      if (k == "auto")
        kernel = Engine::Kernel::Auto;
      else if (k == "vector")
        kernel = Engine::Kernel::Vector;
      else if (k == "scalar")
        kernel = Engine::Kernel::Scalar;
      else {
        std::fprintf(stderr, "--kernel must be auto, vector or scalar, not %s\n", k.c_str());
        return 2;
      }
    } else if (a == "--sleep")
      base.sleep.enabled = true;
    else if (a == "--sleep-velocity")
      base.sleep.velocity = number(a, next(), -1e300, 1e300);
    else if (a == "--sleep-time")
      base.sleep.time = number(a, next(), -1e300, 1e300);
    else if (a == "--sleep-awake-start")
      base.sleep.start_asleep = false;
    else if (a == "--phi")
      base.phi = number(a, next(), -1e300, 1e300);
    else if (a == "--dt-fraction")
      base.dt_fraction = number(a, next(), -1e300, 1e300);
    else if (a == "--skin")
      base.neighbor.skin = number(a, next(), -1e300, 1e300);
    else if (a == "--seed")
      base.seed = static_cast<uint64_t>(number(a, next(), 0, 9007199254740992.0, true));  // 2^53: exact
    else if (a == "--time")
      sim_time = number(a, next(), 1e-9, 1e9);
    else if (a == "--transient")
      transient = number(a, next(), 0, 1e9);
    else if (a == "--record-every")
      record_every = static_cast<int>(number(a, next(), 1, 1e9, true));
    else if (a == "--restitution")
      restitution_only = true;
    else if (a == "--stress")
      stress = true;  // with --record-every: whole-box grid, cell 1 d, w = 2 d
    else if (a == "--surface")
      surface = true;  // with --record-every: sigma_rr(theta), 36 bins
    else {
      std::fprintf(stderr, "granular_drag_bench: unknown option '%s'\n", a.c_str());
      usage(stderr);
      return 2;
    }
  }
  if (restitution_only) {
    // error of a head-on small-small collision's e_n against the clamped
    // law's closed form at this dt_fraction (phase-averaged over 8 offsets
    // is the test's job; one collision here)
    base.derive();
    // simulateBinaryCollision steps until the contact ends or 100 collision
    // times and 10 approach times have passed (gap 0.1, speed 0.01)
    const double bound =
        (100.0 * collisionTime(base.contact.kn, base.derived.eta_n, 0.5) + 10 * 0.1 / 0.01) / base.derived.dt;
    if (!(bound <= kMaxSteps)) {
      std::fprintf(
          stderr,
          "granular_drag_bench: --dt-fraction = %g gives dt = %g t0: the --restitution collision may "
          "take %.3g steps, above the %.0g allowed: raise --dt-fraction\n",
          base.dt_fraction, base.derived.dt, bound, kMaxSteps);
      return 2;
    }
    const BinaryCollision c = simulateBinaryCollision(base, 1.0, 1.0, 0.01, 0.0);
    const double e = restitution(base.contact.kn, base.derived.eta_n, 0.5);
    std::printf("restitution dt_fraction=%g e_n=%.8f closed=%.8f rel_err=%.3e\n", base.dt_fraction, c.e_n, e,
                std::fabs(c.e_n - e) / e);
    return 0;
  }
  if ((stress || surface) && record_every == 0) {
    std::fprintf(stderr,
                 "granular_drag_bench: %s accumulates the recorded contacts: give --record-every K too "
                 "(without it no contact is recorded)\n",
                 stress ? "--stress" : "--surface");
    return 2;
  }
  if (sim_time <= 0 && transient >= 0) {
    std::fprintf(stderr,
                 "granular_drag_bench: --transient needs --time (it is a part of the run's sim time)\n");
    return 2;
  }
  if (sim_time > 0 && transient >= sim_time) {
    std::fprintf(
        stderr,
        "granular_drag_bench: --transient = %g is out of range: valid [0, --time = %g) (V is the mean "
        "speed after it)\n",
        transient, sim_time);
    return 2;
  }
  // The step counts of every N, checked before any packing is made (in
  // double: a long from lround(1 / 1e-300) is -2^63); and every scene's
  // values, so that a bad one (--dt-fraction 2) is refused before the
  // table's header is printed, not after it.
  std::vector<long> run_steps, start_steps;
  for (int n : ns) {
    Scene sc = base;
    sc.grains.n = n;
    sc.validate();
    if (sim_time <= 0) {
      run_steps.push_back(std::max(100L, static_cast<long>(budget / (n + 1))));
      start_steps.push_back(run_steps.back());
      continue;
    }
    sc.derive();
    const double dt = sc.derived.dt;
    const double steps = std::round(sim_time / dt);
    const double start = std::round((transient >= 0 ? transient : 0.5 * sim_time) / dt);
    if (!(steps >= 1 && steps <= kMaxSteps)) {
      std::fprintf(
          stderr,
          "granular_drag_bench: --time = %g at dt = %g t0 (--dt-fraction %g) is %.3g steps: valid 1 to "
          "%.0g steps\n",
          sim_time, dt, sc.dt_fraction, steps, kMaxSteps);
      return 2;
    }
    if (!(start < steps)) {
      std::fprintf(
          stderr,
          "granular_drag_bench: --transient = %g leaves no step of the run after it (%.0f of %.0f steps "
          "at dt = %g t0): lower --transient or raise --time\n",
          transient >= 0 ? transient : 0.5 * sim_time, start, steps, dt);
      return 2;
    }
    run_steps.push_back(static_cast<long>(steps));
    start_steps.push_back(static_cast<long>(start));
  }
  std::printf("# phi=%g, F_drag=%g, dt=t_c*%g, skin=%g, threads %d, sleep %s, ledger %s, seed %llu\n",
              base.phi, base.drag_force, base.dt_fraction, base.neighbor.skin, base.compute.threads,
              base.sleep.enabled ? "on" : "off", ledger ? "on" : "off",
              static_cast<unsigned long long>(base.seed));
  std::printf("%10s %10s %10s %10s %12s %8s %8s %8s %8s %8s %12s %12s %8s\n", "N", "pack_s", "steps", "run_s",
              "pstep_per_s", "kick_%", "nbr_%", "force_%", "kick2_%", "rebuilds", "V", "res/work", "asleep");
  for (std::size_t in = 0; in < ns.size(); ++in) {
    const int n = ns[in];
    Scene sc = base;
    sc.grains.n = n;
    auto t0 = std::chrono::steady_clock::now();
    Engine e(sc);
    double pack = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    e.enableLedger(ledger);
    e.useKernel(kernel);
    const int warm = sim_time > 0 ? 0 : 200;
    e.step(warm);
    const StepProfile p0 = e.profile();
    const long steps = run_steps[in];
    const long t_start = start_steps[in];
    double x_start = 0, sleep_sum = 0;
    long sleep_samples = 0;
    const long chunk = record_every > 0 ? record_every : 100;
    StressField field;
    SurfaceStressAccumulator surf;
    if (stress) field.reset(StressGridSpec::wholeBox(e.state(), 1.0, 2.0));
    if (surface) surf.reset(36);
    t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < steps;) {
      if (k == t_start) x_start = e.intruder().x;
      long m = std::min(chunk, steps - k);
      if (k < t_start && k + m > t_start) m = t_start - k;
      e.step(static_cast<int>(m), record_every > 0);
      k += m;
      if (stress) field.accumulate(e);
      if (surface) surf.accumulate(e);
      if (sc.sleep.enabled) {
        sleep_sum += e.sleepingCount() / double(n);
        ++sleep_samples;
      }
    }
    double run = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    const StepProfile& p = e.profile();
    double tot = p.total() - p0.total();
    double V = sim_time > 0 ? (e.intruder().x - x_start) / ((steps - t_start) * e.dt()) : NAN;
    double res = NAN;
    if (ledger) {
      EnergyLedger L = e.energy();
      res = L.residual() / std::max(std::fabs(L.work_in), 1e-300);
    }
    std::printf("%10d %10.2f %10ld %10.3f %12.4g %8.1f %8.1f %8.1f %8.1f %8d %12.6g %12.4g %8.3f\n", n, pack,
                steps, run, steps * double(n + 1) / run, 100 * (p.kick_drift - p0.kick_drift) / tot,
                100 * (p.neighbors - p0.neighbors) / tot, 100 * (p.forces - p0.forces) / tot,
                100 * (p.kick - p0.kick) / tot, p.rebuilds - p0.rebuilds, V, res,
                sleep_samples ? sleep_sum / sleep_samples : 0.0);
    std::fflush(stdout);
  }
  return 0;
}
}  // namespace

// A bad value (a SceneError from the engine's checks, say --sleep-time 1e9)
// or any other failure: its message and exit status 2, not std::terminate.
int main(int argc, char** argv) {
  try {
    return benchMain(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "granular_drag_bench: %s\n", e.what());
    return 2;
  }
}
